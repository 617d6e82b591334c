"""The one layer that knows file formats: YAML profiles and specs in, MCAP in and out."""
