"""``python -m piezoid`` runs the command-line interface."""

from piezoid.cli.main import main

if __name__ == "__main__":
    main()
