"""Cell studies: many solves of one scenario with some keys varied, locally or on a cluster.

:mod:`.spec` reads a study file into its cases, :mod:`.runner` solves them on
any :class:`concurrent.futures.Executor`, :mod:`.store` keeps each finished
case and writes the table, :mod:`.figures` draws it and :mod:`.command` is
``coordchart study``.
"""
