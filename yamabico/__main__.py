"""``python -m yamabico`` works like ``yamabico``."""

from __future__ import annotations

from yamabico.cli import main

if __name__ == "__main__":
    main()
