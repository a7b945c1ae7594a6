"""deixis package."""
