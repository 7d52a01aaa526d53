"""Native (C) FMUs: generic C kernels that execute what the Python models design (see README.md)."""
