"""``python -m dcaverify ...`` is the ``dca`` command."""

from dcaverify.cli import main

if __name__ == "__main__":
    main()
