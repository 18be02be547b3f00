"""What the registry raises: every message is one line naming the artifact or file, and what to do about it."""

from __future__ import annotations


class RegistryError(LookupError):
    pass


class DamagedArtifact(RegistryError):
    """A registered artifact whose files are gone or changed: the message names it and how to rebuild it."""


class StoreError(RegistryError):
    """The store itself is unusable: `$PARKOUR_HOME` not a writable directory, the index or MLflow's database
    damaged, the disk full."""


def database_error(what: str, path, error: Exception, how: str) -> StoreError:
    reason = str(getattr(error, "orig", None) or error).splitlines()[0]
    return StoreError(f"{what} {path} is damaged or unreadable ({reason}); {how}")
