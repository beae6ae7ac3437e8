"""The mission builders' defaults (``missions.builders``), apart so the CLI's ``--help`` shows them
without loading pydantic or numpy."""

from typing import Final

CANAL_WIDTH_M = 20.0
CANAL_WALL_SIDE: Final = "starboard"
CANAL_WALL_DISTANCE_M = 4.0  # the paper's canal standoff
CANAL_CRUISE_SPEED_MPS = 1.5
TARGET_SPEED_MPS = 1.0  # the paper's Figure 7 target, about 1 m/s
TARGET_TURN_RATE_DPS = 0.0
TARGET_DURATION_S = 400.0
TARGET_HEADING_DEG = 0.0
TARGET_START_DISTANCE_M = 10.0
TARGET_FOLLOW_DISTANCE_M = 8.5  # the paper's ideal range
