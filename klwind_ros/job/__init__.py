"""The main job: nodes as processes, case results, tables and figures."""
