"""The `sortcell` command line: parse flags, call the library, print; no rules of its own."""

from app.cli.main import main as main
