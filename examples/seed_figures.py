"""The seed paper's figures: point-obstacle cases (Figs. 3b-5b), the line obstacle (Fig. 6b), two arms (Fig. 7) and
their chart (Fig. 9), in one picture of six panels."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from coordchart.chart import Arm, VirtualObstacle, build_chart, bundled_scenario_path, load_scenario, segment_obstacle
from coordchart.chart.plot import (
    draw_arms,
    draw_chart,
    draw_paths,
    draw_point_virtual_obstacle,
    draw_virtual_obstacle,
    label_workspace,
)

OUT = Path("out/examples")
#: Distances of the point obstacles from the base, cm, at 45° (seed Figs. 3b, 4b, 5b).
POINT_RADII = (5.29, 28.0, 45.0)


def main() -> None:
    """Write seed_figures.png."""
    OUT.mkdir(parents=True, exist_ok=True)
    arm = Arm("seed arm", (0.0, 0.0), (37.0, 23.0))
    fig, axes = plt.subplots(2, 3, figsize=(16, 10.5), layout="constrained")
    for k, (ax, r) in enumerate(zip(axes[0], POINT_RADII, strict=True)):
        draw_point_virtual_obstacle(arm, r * np.array([np.sin(np.pi / 4), np.cos(np.pi / 4)]), ax)
        ax.set_title(f"Fig. {3 + k}b: V(p) of a point p at {r} cm, 45°\n(red: tips at which the arm touches p)")
        label_workspace(ax, "cm")
    line = VirtualObstacle(arm, segment_obstacle([-70.0, 29.0], [70.0, 29.0]))
    label_workspace(draw_virtual_obstacle(line, axes[1, 0]), "cm")
    axes[1, 0].set_title("Fig. 6b: V(A) of the line y = 29 cm\n(red: tips at which the arm touches the line)")
    scenario = load_scenario(bundled_scenario_path("transit_a"))
    draw_paths(scenario, axes[1, 1])
    draw_arms(scenario, 0.0, 0.0, axes[1, 1])
    axes[1, 1].legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=2)
    axes[1, 1].set_title("Fig. 7: two arms at their starts (circles),\npaths dashed to their goals (squares)")
    draw_chart(build_chart(scenario), axes[1, 2])
    axes[1, 2].legend(fontsize=9, loc="lower right")
    axes[1, 2].set_title("Fig. 9: their coordination chart\n(grey: the arms collide at (s1, s2))")
    fig.savefig(OUT / "seed_figures.png", dpi=80)
    print(f"wrote {OUT / 'seed_figures.png'}")


if __name__ == "__main__":
    main()
