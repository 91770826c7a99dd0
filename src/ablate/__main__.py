"""``python -m ablate ...``: the same command as ``ablate ...`` (ablate.cli)."""

from ablate.cli import main

if __name__ == "__main__":
    main()
