"""Command-line tools of the control side (no DDS)."""
