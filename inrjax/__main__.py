"""``python -m inrjax [overrides]``: the main job (:mod:`inrjax.app.cli`)."""

from inrjax.app.cli import main

if __name__ == "__main__":
    main()
