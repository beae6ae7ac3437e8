"""Names and SI units of the simulator's history columns (``SimResult.history``)."""

__all__ = ["HISTORY_COLUMNS"]

HISTORY_COLUMNS = (
    "t_s", "north_m", "east_m", "yaw_rad", "speed_mps", "yaw_rate_rad_s", "course_cmd_rad",
    "speed_cmd_mps", "heading_cmd_rad", "wall_sensed_m", "target_est_north_m", "target_est_east_m",
    "theta_ur", "track_status", "current_north_mps", "current_east_mps", "ground_velocity_north_mps",
    "ground_velocity_east_mps", "wall_mode",
)
