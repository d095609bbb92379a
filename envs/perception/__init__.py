"""Head-camera rendering, point clouds, and CLIP + Flare visual features."""
