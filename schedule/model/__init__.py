"""The data model: time laws, coordination curves, motions, trajectories, candidates and verification records.

Data only: nothing here plans, checks or writes. Every layer above builds on these types.
"""
