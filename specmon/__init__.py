"""specmon: final-approach specification monitor.

One import namespace over three folders of the repository:

- ``specmon`` (folder ``specmon/``): the core — the runway threshold frame, runways,
  traces, specifications, monitors and reports. It imports nothing from the floors above.
- ``specmon.adapters`` (folder ``adapters/``): sources of samples — flight files, live links.
- ``specmon.sim`` (folder ``sim/``): the bundled autoland and its falsification.
- ``specmon.cli`` (folder ``specmon/cli/``): the command line, the top floor, which wires
  sources to monitors to reports; ``specmon.api`` its Python twin (``specmon.check``,
  ``specmon.stats``), re-exported here lazily.
"""

__version__ = "0.1.0"

#: the Python API (specmon/api.py), loaded on first use so that ``import specmon`` stays cheap
_API = ("check", "stats", "Results", "options")


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'specmon' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
