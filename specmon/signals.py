"""Signal names: each named once here and used everywhere by that name.

Geodetic columns come from the sources (adapters, simulator); frame columns are computed by
:mod:`specmon.frame`. All values in SI units: seconds, metres, m/s, degrees for angles,
deg/s for rates.

Runway threshold frame (paper §II.B): origin at the centre of the (displaced) threshold,
``x`` backward along the runway axis (positive on approach), ``y`` to the LEFT of the
extended centreline as seen looking in the landing direction, ``h`` up (height above the
threshold).  Velocities: ``u`` along the approach towards the runway (positive while
closing), ``v = dy/dt`` (positive drifting left), ``w`` vertical, positive while
descending.  Where attitude is known, u, v, w may be body-frame velocities instead (the
trace's ``velocity_basis`` says which); the specifications are symmetric in y and v, so
the verdicts do not depend on the lateral sign.
"""

# time
TIME = "time"  # s; POSIX epoch seconds when the source has absolute time

# geodetic (from sources)
LAT = "lat"  # deg
LON = "lon"  # deg
ALT = "alt"  # m, in the datum given by the trace's ``alt_datum``
GROUNDSPEED = "groundspeed"  # m/s
TRACK = "track"  # deg true, course over ground
VERTICAL_RATE = "vertical_rate"  # m/s, positive climbing
ONGROUND = "onground"  # bool
AIRSPEED = "airspeed"  # m/s, as the source logs it (indicated: readsb IAS, VFR_HUD; ULog/DataFlash say which)

# attitude and rates (optional)
PHI, THETA, PSI = "phi", "theta", "psi"  # deg (psi true heading)
P, Q, R = "p", "q", "r"  # deg/s
BODY_U, BODY_V, BODY_W = "body_u", "body_v", "body_w"  # m/s, body frame when known

# runway threshold frame
X, Y, H = "x", "y", "h"
U, V, W = "u", "v", "w"

FRAME = (X, Y, H, U, V, W)
ATTITUDE = (PHI, THETA, PSI, P, Q, R)

# sim: truth and estimate pairs for perception diagnostics
TRUE_PREFIX = "true_"
EST_PREFIX = "est_"

# provenance: the source line (CSV) or message index of each sample, for error messages
LINE = "line"
ALT_GEOMETRIC = "alt_geometric"  # m, GNSS altitude when a format has it beside the barometric one
BARO_ALT = "baro_alt"  # m above the barometer's calibration point (DataFlash BARO)

# sim: the controller's commands (cmd_rudder_deg, ...), beside the truth and estimate pairs
CMD_PREFIX = "cmd_"

# the numeric signals a trace may carry, for checking the names a specification file uses
# (a name missing from one trace makes its specifications unknown; a name in no schema at all
# is a typo, refused when the file is loaded)
SCHEMA = (TIME, LAT, LON, ALT, ALT_GEOMETRIC, BARO_ALT, GROUNDSPEED, TRACK, VERTICAL_RATE, AIRSPEED,
          *ATTITUDE, BODY_U, BODY_V, BODY_W, *FRAME)
_PAIRED = (*FRAME, *ATTITUDE)


def known(name: str) -> bool:
    """A signal name some trace may carry: the schema, the sim's true_/est_ pairs and its
    est_valid and cmd_* columns."""
    if name in SCHEMA:
        return True
    for prefix in (TRUE_PREFIX, EST_PREFIX):
        if name.startswith(prefix) and (name[len(prefix):] in _PAIRED or name == EST_PREFIX + "valid"):
            return True
    return name.startswith(CMD_PREFIX) and len(name) > len(CMD_PREFIX)
