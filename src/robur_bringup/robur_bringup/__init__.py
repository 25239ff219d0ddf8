"""robur_bringup package."""
