"""Global 21 cm signal models: physical (after Mirocha / ARES), tanh, Gaussian."""
