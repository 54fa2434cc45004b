"""``python -m underact_cli``: the command line, as ``underact``."""

from .cli.app import main

if __name__ == "__main__":
    main()
