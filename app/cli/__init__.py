"""The `sortcell` command line: parse flags, call the library, print; no rules of its own.

The console entry is `app.cli:main`; one module per family of commands (batch, line, experiments, serve).
"""

from app.cli.main import main as main
