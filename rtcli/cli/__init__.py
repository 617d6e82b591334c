"""Typer commands, one thin module per command."""
