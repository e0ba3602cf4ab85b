"""The ``coordchart`` command line: ``check``, ``chart``, ``solve``, ``replay`` and ``study``."""
