"""specmon: final-approach specification monitor.

Core package: the runway threshold frame, runways, traces, specifications, monitors and
reports. It knows nothing of adapters (``adapters/``) or the simulator (``sim/``).
"""

__version__ = "0.1.0"
