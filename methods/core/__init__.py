"""The infrastructure of ``methods/``: what every method shares, kept apart from the solvers.

The registry registers the methods of the modules directly in ``methods/`` (one solver each); the
modules of this package (the statuses, the method interface and its meter, the start policy of
local methods, the registry, external methods and their protocol, compiled loops) hold none.
"""
