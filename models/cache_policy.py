"""How long the build cache keeps what it no longer uses (models/native.py prunes it).

Light on purpose: the command line checks the setting before any command runs, without
loading CasADi.
"""

from __future__ import annotations

import os

from models.errors import UserError

#: Days a cache entry (a compiled library, an FMU's folder) is kept unused before the next
#: build removes it; ``$SALIENT_SEAT_CACHE_DAYS`` sets another number (0: keep everything).
CACHE_KEEP_DAYS = 30.0


def cache_keep_days() -> float:
    """:data:`CACHE_KEEP_DAYS`, or ``$SALIENT_SEAT_CACHE_DAYS`` when set."""
    text = os.environ.get("SALIENT_SEAT_CACHE_DAYS", "").strip()
    if not text:
        return CACHE_KEEP_DAYS
    try:
        days = float(text)
    except ValueError:
        days = -1.0
    if not days >= 0.0:
        raise UserError(f"SALIENT_SEAT_CACHE_DAYS: expected a number of days >= 0 (0 keeps"
                        f" every cache entry), got {text!r}")
    return days
