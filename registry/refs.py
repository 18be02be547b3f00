"""Artifact references: `name@v3` (a version), `name@champion` (an alias), `name@latest` (the highest version)."""

from __future__ import annotations

import re
from dataclasses import dataclass

NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
_REF_RE = re.compile(r"^(?P<name>[A-Za-z0-9][A-Za-z0-9_.\-]*)@(?P<sel>[A-Za-z0-9_\-]+)$")
_VERSION_RE = re.compile(r"^v(?P<n>[0-9]+)$")
LATEST = "latest"


@dataclass(frozen=True)
class Ref:
    name: str
    version: int | None = None
    alias: str | None = None

    def __str__(self) -> str:
        return f"{self.name}@v{self.version}" if self.version is not None else f"{self.name}@{self.alias}"


def parse_ref(text: str, allow_bare: bool = False) -> Ref:
    """Parse `name@vN` / `name@alias`; with `allow_bare`, a plain `name` means `name@latest` (CLI convenience)."""
    text = str(text).strip()
    if allow_bare and "@" not in text and NAME_RE.match(text):
        return Ref(text, alias=LATEST)
    m = _REF_RE.match(text)
    if not m:
        raise ValueError(f"bad artifact reference {text!r}: expected name@v3 or name@alias")
    version = _VERSION_RE.match(m["sel"])
    if version:
        return Ref(m["name"], version=int(version["n"]))
    return Ref(m["name"], alias=m["sel"])


def check_alias(alias: str) -> str:
    """An alias users may set: MLflow reserves `latest` and version-like names (`v3`)."""
    if not re.fullmatch(r"[A-Za-z0-9_\-]+", alias or ""):
        raise ValueError(f"bad alias {alias!r}: use letters, digits, '_' or '-'")
    if alias.lower() == LATEST or _VERSION_RE.match(alias.lower()):
        raise ValueError(f"alias {alias!r} is reserved (latest and vN are resolved by version number)")
    return alias
