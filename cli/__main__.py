"""`python -m robotask.cli`: the same as the `robotask` command."""

from robotask.cli.entry import main

main()
