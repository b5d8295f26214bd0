"""``python -m cleave.cli``: the ``cleave`` command."""

from cleave.cli import main

main()
