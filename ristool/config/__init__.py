"""Typed configuration: dataclass schemas behind `conf/`, and composition through Hydra's compose API."""
