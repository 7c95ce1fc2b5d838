"""piezoid: models and controllers for piezoelectric actuators from CSV logs.

Importing the package is cheap on purpose: it loads nothing but this module.
The numeric subpackages (``piezoid.data``, ``piezoid.hysteresis``, ...) are
imported explicitly by whoever needs them.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
