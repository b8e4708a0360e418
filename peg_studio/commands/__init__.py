"""One module per `peg-studio` subcommand: each defines `add_parser` and `run`."""
