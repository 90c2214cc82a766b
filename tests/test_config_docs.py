"""docs/config.md is generated from the code's defaults: the two must agree."""

from pathlib import Path

from experiments.config_docs import config_reference, field_docs


def test_the_config_reference_page_matches_the_code():
    page = (Path(__file__).parent.parent / "docs" / "config.md").read_text()
    assert page == config_reference(), "docs/config.md is stale: python -m experiments.config_docs > docs/config.md"


def test_every_config_field_is_documented():
    from experiments.moglow_config import KEY_DOCS, MOGLOW_DEFAULTS
    from moglow.data import WindowSpec
    from moglow.model import MoGlowConfig
    from pointing_task.config import PointingEnvCfg
    from rsl_amp import AMPConfig

    assert set(KEY_DOCS) == set(MOGLOW_DEFAULTS)
    for cls in (PointingEnvCfg, AMPConfig, MoGlowConfig, WindowSpec):
        docs = field_docs(cls)
        missing = [f for f in cls.__dataclass_fields__ if f not in docs and f != "amp_dim"]
        assert not missing, (cls.__name__, missing)
