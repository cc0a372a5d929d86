# Marching cubes of the label-probability volume at p = 0.5.
method: cubes
level: 0.5
