# Breath-hold sweeps: frames recorded while the button is held; every third trains (paper).
mode: button
stride: 3
