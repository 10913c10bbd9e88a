"""``python -m irb120_adapt.viz RESULT [--serve] [--html OUT]``: the playback command."""

from .cli import playback_main

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(playback_main())
