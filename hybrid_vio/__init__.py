"""hybrid_vio: visual-inertial localisation and biological census for small underwater vehicles.

The estimator and inference live in the C++ runtime (``runtime_cpp/``), reached from Python
through :mod:`hybrid_vio.runtime`; this package owns data, simulation, training, export,
evaluation and reports around it.
"""

__version__ = "0.1.0"
