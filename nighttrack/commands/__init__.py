"""Subcommands of the ``nighttrack`` CLI; one module each (``HELP``, ``add_arguments``, ``run``)."""
