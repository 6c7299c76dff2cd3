"""The paper's figures to compare with (Algabri & Choi 2022, Tables 1–5): total, average and std per row.

Transcribed from /work/shared/paper.txt. Rates are the averages over the successful experiments
(the paper prints "-" for failed ones); its std is the sample std (checked on Table 2's fps and N).
"""

from __future__ import annotations

# Row key → label, in the paper's order. The keys are :class:`bench.evaluation.RunRow` properties.
ROWS: tuple[tuple[str, str], ...] = (
    ("target_m", "Target's travel distance (m)"),
    ("robot_m", "Robot's travel distance (m)"),
    ("robot_time_s", "Robot's travel time (s)"),
    ("mean_speed", "Robot's average velocity (m/s)"),
    ("N", "No. of frames (N)"),
    ("N_m", "No. of frames for model (N_m)"),
    ("n", "Successfully tracked (frames) (n)"),
    ("lost_model", "No. of lost frames by model"),
    ("lost_noise", "Lost frames due to noise"),
    ("lost", "Lost track of the target (frames)"),
    ("tracked_s", "Successfully tracked (s)"),
    ("lost_s", "Lost track of the target (s)"),
    ("rate", "Successful tracking rate"),
    ("rate_model", "Successful tracking rate for model"),
    ("fps", "fps"),
)

# Rows whose total the paper leaves out ("-"): averaged per run, and over successful runs for rates.
NO_TOTAL = frozenset({"mean_speed", "rate", "rate_model", "fps"})
SUCCESSFUL_ONLY = frozenset({"rate", "rate_model"})


def _t(*rows: tuple[float | None, float, float]) -> dict[str, tuple[float | None, float, float]]:
    return dict(zip((k for k, _ in ROWS), rows))


# group "<scenario>/<features>" → table number, successes, and per row (total, average, std)
PAPER: dict[str, dict] = {
    "corridor_blue/4": {"table": 2, "successes": 13, "runs": 13, "rows": _t(
        (406.75, 31.29, 0.38), (379.51, 29.19, 0.70), (514.05, 39.54, 0.91), (None, 0.74, 0.02),
        (12797, 984.38, 29.12), (12723, 978.69, 30.40), (12642, 972.46, 43.76), (81, 6.23, 20.10),
        (74, 5.69, 7.85), (155, 11.92, 26.85), (507.86, 39.07, 1.66), (6.19, 0.48, 1.07),
        (None, 0.99, 0.03), (None, 0.99, 0.02), (None, 24.89, 0.51))},
    "corridor_white/4": {"table": 3, "successes": 12, "runs": 13, "rows": _t(
        (385.43, 29.65, 0.54), (360.46, 27.73, 0.33), (559.42, 43.03, 4.12), (None, 0.65, 0.06),
        (13874, 1067.23, 110.50), (13717, 1055.15, 102.06), (13614, 1047.23, 97.14), (103, 7.92, 12.17),
        (157, 12.08, 14.11), (260, 20.00, 25.22), (549.01, 42.23, 3.65), (10.40, 0.80, 0.99),
        (None, 0.98, 0.02), (None, 0.99, 0.01), (None, 24.80, 0.95))},
    "corridor_black/4": {"table": 4, "successes": 11, "runs": 13, "rows": _t(
        (362.70, 27.90, 3.41), (339.40, 26.11, 2.99), (511.21, 39.32, 2.50), (None, 0.66, 0.06),
        (12347, 950, 62.57), (11705, 900, 55.60), (11460, 882, 55.33), (245, 19, 11.37),
        (642, 49, 19.16), (887, 68, 26.43), (474.53, 36.50, 2.25), (36.69, 2.82, 1.09),
        (None, 0.93, 0.03), (None, 0.98, 0.01), (None, 24.16, 0.55))},
    "corridor_black/2": {"table": 5, "successes": 8, "runs": 13, "rows": _t(
        (343.54, 26.43, 4.06), (326.03, 25.08, 3.70), (563.83, 43.37, 7.50), (None, 0.60, 0.14),
        (13925, 1071.15, 184.73), (12573, 967.15, 111.51), (11041, 849.31, 123.09), (1532, 117.85, 147.25),
        (1352, 104.00, 117.25), (2884, 221.85, 249.49), (446.90, 34.38, 4.77), (116.92, 8.99, 10.24),
        (None, 0.90, 0.04), (None, 0.95, 0.03), (None, 24.70, 0.65))},
}

# Paper §4.3 / Table 1: the shirt colors and what each group is.
TABLE1 = (("corridor_blue/4", "four", "Blue"), ("corridor_white/4", "four", "White"),
          ("corridor_black/4", "four", "Black"), ("corridor_black/2", "two (color, height)", "Black"))
