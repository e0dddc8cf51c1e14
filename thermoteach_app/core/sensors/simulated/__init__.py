"""The simulated teaching cell: scene, heat trace, ray-cast sensors, chessboard views."""
