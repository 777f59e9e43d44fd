"""``python -m cbdsl`` runs the command line."""

from cbdsl.cli.app import entry

entry()
