#!/usr/bin/env python3
"""Copies the table of docs/results/summary.md (written by the measuring scripts) into README.md."""
import argparse

from script_common import sync_readme

if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__).parse_args()
    sync_readme()
