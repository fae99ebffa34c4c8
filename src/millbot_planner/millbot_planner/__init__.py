"""millbot_planner: tool paths (CSV, generators, G-code), time law and inverse kinematics (seed 002 §III)."""
