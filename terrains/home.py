"""`$PARKOUR_HOME`, the store's directory (default `./.parkour`), resolved in one place.

It lives in the lowest layer because both ends of the data flow need it: the terrain catalogue keeps user terrains
in `$PARKOUR_HOME/terrains/` and the registry keeps the artifact store there; the registry may import terrains,
terrains may import nothing above them. An empty value counts as unset.
"""

from __future__ import annotations

import os
from pathlib import Path

DEFAULT_HOME = ".parkour"


def parkour_home() -> Path:
    """The absolute store directory, read from the environment at each call (tests and workers set it)."""
    return Path(os.environ.get("PARKOUR_HOME") or DEFAULT_HOME).expanduser().resolve()
