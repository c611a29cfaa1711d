"""Config of a cgfem run: schema (pydantic, frozen) and YAML loading with ``--set`` overrides.

>>> from cgfem.config import load_config
>>> cfg = load_config("configs/paper_shear.yaml", ["protocol.permeation.velocity_um_per_s=0.35"])
>>> cfg.material.pg.alpha1_MPa
0.046
"""

from cgfem.config.load import config_hash, dump_config, load_config, load_config_dict, parse_overrides
from cgfem.config.schema import Config

__all__ = ["Config", "config_hash", "dump_config", "load_config", "load_config_dict", "parse_overrides"]
