"""The one typed configuration: frozen dataclasses with the reference study's numbers as defaults.

A TOML file overrides any subset, e.g.::

    [signal]
    moving_average_s = 0.02
    [session]
    trials_per_voice = 120

`schema` declares every section, its settings (meaning, default, range) and the rules that relate
several keys; `loader` reads a file into those dataclasses and checks it whole, so a file that
`robopatient config --config` accepts is one every command accepts. `fields` is how a setting is
declared.
"""

from robopatient.config.fields import Broken, ConfigError, section, setting
from robopatient.config.loader import (
    CALIBRATED_KEYS,
    allowed_text,
    check_config,
    config_from_dict,
    config_to_dict,
    load_config,
    with_calibration,
)
from robopatient.config.schema import (
    PITCH_MAX,
    PITCH_MIN,
    SIGNED_24,
    AbdomenConfig,
    AcquisitionConfig,
    AgentName,
    AnalysisConfig,
    AudioBackend,
    AudioConfig,
    AutopilotConfig,
    BayesConfig,
    Config,
    EmulatorConfig,
    FaceConfig,
    KioskConfig,
    LearningConfig,
    LslConfig,
    NidaqConfig,
    PlateConfig,
    PPOConfig,
    RecordsConfig,
    ReplayConfig,
    SelftestConfig,
    SerialConfig,
    SessionConfig,
    SignalConfig,
    TeachingConfig,
    UIConfig,
    XapiConfig,
    interactive_preset,
)

__all__ = [
    "CALIBRATED_KEYS", "PITCH_MAX", "PITCH_MIN", "SIGNED_24", "AbdomenConfig", "AcquisitionConfig", "AgentName",
    "AnalysisConfig", "AudioBackend", "AudioConfig", "AutopilotConfig", "BayesConfig", "Broken", "Config",
    "ConfigError", "EmulatorConfig",
    "FaceConfig", "KioskConfig", "LearningConfig", "LslConfig", "NidaqConfig", "PPOConfig", "PlateConfig",
    "RecordsConfig", "ReplayConfig", "SelftestConfig", "SerialConfig", "SessionConfig", "SignalConfig",
    "TeachingConfig", "UIConfig", "XapiConfig", "allowed_text", "check_config", "config_from_dict",
    "config_to_dict", "interactive_preset", "load_config", "section", "setting", "with_calibration",
]
