"""robur_control package."""
