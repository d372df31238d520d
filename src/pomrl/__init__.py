"""pomrl: planner-guided deep RL (PI-A3C) on 2-player 8x8 Mini-Pommerman."""

__version__ = "0.1.0"
