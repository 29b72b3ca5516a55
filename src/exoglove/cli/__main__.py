"""``python -m exoglove.cli``: the ``exoglove`` command."""

from exoglove.cli import main

main()
