"""A volunteer's anatomy at rest: the parametric phantom and the CT label-map volunteer behind
one interface (:class:`sim.anatomy.base.Anatomy`), and :func:`sim.anatomy.volunteers.build`."""
