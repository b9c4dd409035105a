"""Where the real test data live: ../shared beside the repository."""

from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"
OPENSKY = SHARED / "flights" / "opensky"
FR24 = SHARED / "flights" / "fr24" / "JL516_3376ab31.csv"
MAVLINK = SHARED / "flights" / "mavlink"
