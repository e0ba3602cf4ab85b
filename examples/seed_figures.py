"""The seed paper's figures: point-obstacle cases (Figs. 3b-5b), the line obstacle (Fig. 6b), a chart (Fig. 9)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from chart import Arm, VirtualObstacle, build_chart, bundled_scenario_path, load_scenario, segment_obstacle
from chart.plot import draw_chart, draw_point_virtual_obstacle, draw_virtual_obstacle

OUT = Path("out/examples")


def main() -> None:
    """Write seed_figures.png."""
    OUT.mkdir(parents=True, exist_ok=True)
    arm = Arm("seed arm", (0.0, 0.0), (37.0, 23.0))
    fig, axes = plt.subplots(1, 5, figsize=(25, 5))
    for ax, r in zip(axes[:3], (5.29, 28.0, 45.0), strict=True):
        draw_point_virtual_obstacle(arm, r * np.array([np.sin(np.pi / 4), np.cos(np.pi / 4)]), ax)
    draw_virtual_obstacle(VirtualObstacle(arm, segment_obstacle([-70.0, 29.0], [70.0, 29.0])), axes[3])
    draw_chart(build_chart(load_scenario(bundled_scenario_path("transit_a"))), axes[4])
    fig.savefig(OUT / "seed_figures.png", dpi=60)
    print(f"wrote {OUT / 'seed_figures.png'}")


if __name__ == "__main__":
    main()
