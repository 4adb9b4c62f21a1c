"""Small utilities every stage shares: the exception tree, atomic file writes, progress
output, rotation conversions, support-polygon geometry and measure formatting."""
