"""The field model's lab: its benches (`deixis bench fields`), studies and fits, run on deixis_fields' public
engine; nothing here is part of the fields service."""
