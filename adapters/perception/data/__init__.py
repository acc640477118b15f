"""Data shipped with the perception adapters (the detector label mapping)."""
