"""Report writers: terminal tables, JSON (``specmon-report/1``), a self-contained HTML page
and JUnit XML.  They read only the result objects of :mod:`specmon.result`.

matplotlib is imported by the HTML writer only when it draws, so importing this package
(and running ``specmon check`` without ``--html``) stays fast.
"""

from .html import write_html
from .json_report import SCHEMA_ID, to_json, write_json
from .junit import write_junit
from .terminal import render_fleet, render_flight

__all__ = ["SCHEMA_ID", "render_fleet", "render_flight", "to_json", "write_html", "write_json", "write_junit"]
