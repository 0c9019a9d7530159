"""What the issues promise a user, written down once for the tests that check it."""

#: Keys of ``rise-arm track --json`` (and of each controller's entry in ``compare --json``).
TRACK_JSON_KEYS = (
    "robot",
    "plant",
    "nv",
    "n_base_params",
    "controller",
    "rms_error",
    "rms_error_final",
    "rms_torque",
    "max_abs_torque",
    "effort_limit_exceeded",
    "position_limit_exceeded",
    "success",
)
