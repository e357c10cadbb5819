import pytest

from mract import config


@pytest.fixture(scope="session")
def joint():
    return config.load("antagonistic-joint")


@pytest.fixture(scope="session")
def mra():
    return config.load("mra-150")


@pytest.fixture(scope="session")
def dasa():
    return config.load("dasa-hall")
