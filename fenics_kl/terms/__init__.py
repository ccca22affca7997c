"""Energy terms, one per effect a scene can switch on (seed eq. (51), (52), (62), (35)).

Each function returns a UFL scalar form (or integrand) built on a
:class:`fenics_kl.discretisation.ShellDiscretisation`; a model adds only the terms its scene asks
for, so an effect switched off is never built, compiled or assembled.
"""
