"""The DBManager of the paper (§3.5): a repository of configuration data and secrets.

Embedded by default (one SQLite file, :class:`ConfigStore`), read by controllers through
the runtime (``self.config[...]`` for the :class:`Parameter` s their class declares),
secrets encrypted at rest (:class:`SecretBox`), and replicated across a team of robots
(:mod:`dcagen.config.replica`, which needs ``pycrdt`` and ``zenoh``, the ``dist`` extra).
It imports nothing from the compiler (``semantics``, ``dcaverify``) nor from the rest of
``dcagen``: the runtime imports it. See ``docs/config.md``.
"""

from dcagen.config.params import (
    MISSING,
    ConfigSource,
    ControllerConfig,
    Parameter,
    ParameterProblem,
    declared,
    resolve,
)
from dcagen.config.secrets import Secret, SecretBox, create_key_file, default_key_path
from dcagen.config.store import SCHEMA_VERSION, ConfigStore, Record, Transaction
from dcagen.config.values import ConfigError, ValueType, check_key

__all__ = [
    "MISSING",
    "SCHEMA_VERSION",
    "ConfigError",
    "ConfigSource",
    "ConfigStore",
    "ControllerConfig",
    "Parameter",
    "ParameterProblem",
    "Record",
    "Secret",
    "SecretBox",
    "Transaction",
    "ValueType",
    "check_key",
    "create_key_file",
    "declared",
    "default_key_path",
    "resolve",
]
