"""robur_hw_sim package."""
