"""The command line: `promisecheck.cli:main` is the `promisecheck` entry point."""
from promisecheck.cli.main import main

__all__ = ["main"]
