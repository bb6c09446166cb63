"""Calibration of the interaction model against measured W_z (``trc calibrate``)."""
