"""The paper's published figures (Tables 1-3), transcribed from its text, for the side by
side comparison in REPORT.md.  ``None`` is the paper's "-" (not reported).

``eta`` is the paper's "search reward rate" eta; it is not defined in the paper (see
SPEC section 3), so it is shown next to both our success rate and our acceptance rate.
Fractions are stored as fractions (0.9802 for 98.02 %).
"""

from __future__ import annotations

#: Table 1, parameter setting: (label, RRT, dRRT, our parameter name)
TABLE1 = (
    ("StepSize", 10, 10, "step_size"),
    ("Threshold for reaching the goal", 5, 5, "goal_threshold"),
    ("Max failed attempt", 20000, 20000, "max_failed"),
    ("P_target", None, 0.9, "p_target"),
    ("Step size scaling factor e", None, 1.2, "e"),
    ("StepSize_max", None, 15, "step_max"),
    ("StepSize_min", None, 1, "step_min"),
)

#: Table 2, "The path planning results of dRRT and RRT" (means over 30 runs)
TABLE2 = {
    "RRT": {"time_s": 0.07971, "length_m": 997.3509, "smoothed_length_m": None, "waypoints": 104.16,
            "searched": 13199.23, "eta": 0.9802, "max_turn_deg": 97.9821, "smoothed_max_turn_deg": None,
            "turns_over_45": 50.68, "smoothed_turns_over_45": None},
    "dRRT": {"time_s": 0.01654, "length_m": 670.6704, "smoothed_length_m": 670.6263, "waypoints": 94.36,
             "searched": 483.88, "eta": 1.0, "max_turn_deg": 100.1452, "smoothed_max_turn_deg": 91.8772,
             "turns_over_45": 11.64, "smoothed_turns_over_45": 7.6},
}

#: Table 3, "The path planning results of ACO, A* and dRRT" (means over 30 runs)
TABLE3 = {
    "ACO": {"time_s": 18.417, "length_m": 738.0945, "smoothed_length_m": None, "waypoints": 538.33,
            "searched": 272511, "eta": 0.6418, "max_turn_deg": 109.4712, "smoothed_max_turn_deg": None,
            "turns_over_45": 91, "smoothed_turns_over_45": None},
    "A*": {"time_s": 0.2643, "length_m": 667.6615, "smoothed_length_m": None, "waypoints": 550.67,
           "searched": 14300, "eta": 0.90, "max_turn_deg": 173.6598, "smoothed_max_turn_deg": None,
           "turns_over_45": 49, "smoothed_turns_over_45": None},
    "dRRT": {"time_s": 0.01468, "length_m": 659.5079, "smoothed_length_m": 659.2376, "waypoints": 93.87,
             "searched": 887.6, "eta": 1.0, "max_turn_deg": 102.7654, "smoothed_max_turn_deg": 92.3524,
             "turns_over_45": 11.23, "smoothed_turns_over_45": 7.7},
}

#: our planner registry names for the paper's labels
METHODS = {"RRT": "rrt", "dRRT": "drrt", "A*": "astar", "ACO": "aco"}
