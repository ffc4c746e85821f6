"""compliant-ds application: MuJoCo simulation, scenes, the viser server, recording and CLI."""
