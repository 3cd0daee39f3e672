"""The robot and its mode graph: URDF + annotations, YAML schema, terrain, section."""
