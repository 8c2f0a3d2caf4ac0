"""The bottom layer: reading typed TOML (errors that name the file and field) and run provenance."""
