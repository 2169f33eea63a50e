"""One module per ``effinav`` subcommand."""
