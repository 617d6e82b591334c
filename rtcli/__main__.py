"""`python -m rtcli` runs the command line."""

from rtcli.cli.app import main

main()
