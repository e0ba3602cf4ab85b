"""Build a scenario in Python (no file), solve it, and print what a user looks at first."""

from pathlib import Path

from coordchart.chart import parse_scenario
from coordchart.schedule import solve

OUT = Path("out/examples")

CELL = {
    "schedule": {"clearance": 0.5},
    "robot1": {
        "base": [0.0, 0.0],
        "links": [37.0, 25.0],
        "radius": 2.5,
        "elbow": -1,
        "velocity_limit": [2.6, 4.0],
        "acceleration_limit": [9.5, 22.0],
        "path": {"type": "line", "start": [41.0, 20.0], "end": [-24.0, 27.0]},
    },
    "robot2": {
        "base": [58.0, -2.7],
        "links": [37.0, 25.0],
        "radius": 2.5,
        "elbow": 1,
        "velocity_limit": [3.3, 4.0],
        "acceleration_limit": [9.9, 14.0],
        "path": {"type": "arc", "start": [69.0, 21.0], "via": [45.0, 30.0], "end": [22.0, 27.0]},
    },
}


def main() -> None:
    """Solve the cell and write its trajectory."""
    result = solve(parse_scenario(CELL, name="python_cell"))
    print(
        f"{result.duration:.4f} s by {result.method}; max(T1*, T2*), each arm alone, "
        f"{result.arms_alone_bound:.4f} s; chart lower bound {result.chart_lower_bound:.4f} s"
    )
    print("baselines:", {k: v and round(v, 4) for k, v in result.baselines.items()})
    print("verification:", result.verification.passed, f"min clearance {result.verification.min_clearance:.4f}")
    OUT.mkdir(parents=True, exist_ok=True)
    print("wrote", result.to_csv(OUT / "python_cell.csv"), result.to_json(OUT / "python_cell.json"))


if __name__ == "__main__":
    main()
