"""Helpers the tests share: hostile inputs (rigid_cases, json_damage), file-access auditing
(opened_files), the tiny active suite (active_cases), a synthetic two-room patch scene
(patch_scene), the visual oracle's perfect evidence (perfect_evidence), what a Rerun recording
holds (rrd_contents), a small saved graph of an embedded tour (tour_graph). Imported as
``helpers.<module>`` (the tests folder is on the import path)."""
