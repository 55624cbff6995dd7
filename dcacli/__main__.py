"""``python -m dcacli ...`` is the ``dca`` command."""

from dcacli.main import main

if __name__ == "__main__":
    main()
