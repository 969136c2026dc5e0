"""Shared fixtures: one biped model per session (MJX compiles are the expensive part)."""

import pytest

from mjx_biped import model


@pytest.fixture(scope="session")
def biped():
    return model.load(model.BipedConfig())


@pytest.fixture(scope="session")
def native_model():
    return model.native_model(model.BipedConfig())
