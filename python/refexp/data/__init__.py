"""Datasets: scene files (`scene_file`), dataset sources as scene sets (`sources`) and
annotating whole scene sets (`annotate`), on one machine or on Ray. Loaded on first use:
``import refexp`` does not import it."""
