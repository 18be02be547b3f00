"""Artifact registry on MLflow 3: register stage outputs, resolve `name@alias|vN`, lineage, aliases.

`from registry import Registry` is cheap: MLflow is imported only when something is written or a shared server is
queried.
"""

from registry.record import ArtifactRecord
from registry.refs import Ref, parse_ref
from registry.store import DamagedArtifact, Registry, RegistryError, StoreError

__all__ = ["ArtifactRecord", "DamagedArtifact", "Ref", "Registry", "RegistryError", "StoreError", "parse_ref"]
