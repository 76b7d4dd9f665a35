"""Model files: SB3 zips that carry their env options, normalisation and action mapping inside,
read without unpickling anything (models/archive.py)."""

from agilequad.models.archive import META_ENTRY, Archive, open_archive
from agilequad.models.files import (
    ModelFileError,
    build_policy,
    load_model,
    normalisation_state,
    policy_spec,
    read_meta,
    restore_normalisation,
    restore_training_state,
    save_model,
)

__all__ = [
    "META_ENTRY",
    "Archive",
    "ModelFileError",
    "build_policy",
    "load_model",
    "normalisation_state",
    "open_archive",
    "policy_spec",
    "read_meta",
    "restore_normalisation",
    "restore_training_state",
    "save_model",
]
