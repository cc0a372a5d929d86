# Marching cubes of the label probability at 0.5.
method: cubes
