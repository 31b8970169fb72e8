"""Optimal control of PCS soft robots (transcription, MPC); filled in by the MPC work."""
