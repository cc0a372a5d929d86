"""Figure scripts: each reads run directories (metrics.json, selection.npz, meshes) and writes PNGs."""
