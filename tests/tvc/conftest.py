"""Shared fixtures for the TVC physics tests."""

from __future__ import annotations

import tomllib
from importlib import resources

import pytest

from tvcfdi.tvc import load_params


@pytest.fixture(scope="session")
def params():
    return load_params()


@pytest.fixture()
def raw_params() -> dict:
    """The default parameter file as a fresh, mutable TOML mapping."""
    text = (resources.files("tvcfdi.tvc") / "data" / "callisto_class.toml").read_text()
    return tomllib.loads(text)
