"""Hysteresis models: classical, modified and rate-dependent Prandtl-Ishlinskii (and TDNN).

Pure numerics: no I/O, no click, no matplotlib. Operator kernels live in
:mod:`piezoid.hysteresis.operators`; each model module fits, evaluates and inverts one
model class.
"""
