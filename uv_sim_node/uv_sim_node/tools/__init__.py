"""Command-line tools (no DDS): batch runs, vehicle description, scenario checks."""
