"""Shared pieces of the command-line entry points."""

from __future__ import annotations

import argparse


class OneLineErrorParser(argparse.ArgumentParser):
    """Reports a bad argument as one line on stderr with exit status 2 (argparse adds the usage otherwise)."""

    def error(self, message: str) -> None:
        self.exit(2, f"error: {message} (see --help)\n")
