"""Derivation of the model JSON from myo-sim."""
