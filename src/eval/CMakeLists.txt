# Trajectory evaluation (pure computation) and its plot (cairo).
