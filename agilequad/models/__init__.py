"""Model files: SB3 zips that carry their env options, normalisation and action mapping inside."""

from agilequad.models.files import (
    META_ENTRY,
    ModelFileError,
    load_model,
    normalisation_state,
    read_meta,
    restore_normalisation,
    save_model,
)

__all__ = [
    "META_ENTRY",
    "ModelFileError",
    "load_model",
    "normalisation_state",
    "read_meta",
    "restore_normalisation",
    "save_model",
]
