"""Shared basics every layer may use: the error type the CLI reports, seeds, the two sides and atomic files."""
