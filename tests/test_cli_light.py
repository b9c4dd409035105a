"""`specmon check` stays light: no simulator, vision, Dask or plotting packages imported."""

from __future__ import annotations

import subprocess
import sys

from datapaths import OPENSKY

HEAVY = ("jsbsim", "cv2", "dask", "distributed", "matplotlib", "rtamt")


def test_check_imports_no_heavy_package():
    code = (
        "import sys\n"
        "from specmon.cli import main\n"
        f"rc = main(['check', {str(OPENSKY / 'VLG8018_20211007.csv')!r}, '--aircraft', 'A320', '--quiet'])\n"
        f"print(rc, [m for m in {HEAVY!r} if m in sys.modules])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split(None, 1) == ["0", "[]\n"] or out.stdout.strip() == "0 []"
