"""Sub-commands of the ``dlmkit`` command line; each module has ``add_parser`` and ``run``."""
