"""``python -m reacher.server``: the entry point of the simulation server, which lives in
:mod:`reacher.simulation.server` with its protocol and client."""

from reacher.simulation.server import main

if __name__ == "__main__":
    main()
