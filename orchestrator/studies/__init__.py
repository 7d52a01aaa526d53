"""Design studies that fan out over many model evaluations (through Dask)."""
