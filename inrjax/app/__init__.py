"""The application at the edge: the Hydra config, the run as a sequence of stage calls, the
simulator's sweeps, the command line. The core packages never import it."""
