"""The ``ssv`` command line. Each module in this package that defines ``register(sub)``
adds its subcommands; :mod:`solver.cli.main` discovers them."""
