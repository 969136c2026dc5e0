"""The `mjx-biped` command: one module per subcommand, discovered by name."""
