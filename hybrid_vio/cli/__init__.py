"""The ``hvio`` command line: one program, one module per subcommand group."""
