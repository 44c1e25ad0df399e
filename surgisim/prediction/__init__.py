"""Physiological disturbance prediction: the rhythms' bands (bands.py), their fundamentals
tracked by autocorrelation (period.py), a Kalman oscillator bank that predicts the disturbance
ahead (harmonic.py), and the baselines it must beat (baselines.py)."""
