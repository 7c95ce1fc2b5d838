"""Controller design (named ``design`` so that python-control stays ``control``).

Pure numerics: every method turns a plant (reduced models and the full transfer
function) into a :class:`~piezoid.design.common.Design`.
"""
