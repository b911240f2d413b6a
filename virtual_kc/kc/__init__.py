"""K&C test sequences, channels, gradients and runs."""
