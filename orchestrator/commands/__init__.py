"""Subcommands of the rotorcosim CLI, one module each (auto-discovered)."""
