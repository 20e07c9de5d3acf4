"""App settings: JSON in the per-user config folder; corrupt settings never block start-up."""
from __future__ import annotations

import json

import pytest

from model import settings as app_settings
from model.settings import AppSettings, load_settings, save_settings, settings_path


@pytest.fixture(autouse=True)
def config_home(tmp_path, monkeypatch):
    monkeypatch.setenv("COART_CONFIG_DIR", str(tmp_path / "config"))
    return tmp_path / "config"


def test_config_folder_follows_xdg_when_not_overridden(tmp_path, monkeypatch):
    monkeypatch.delenv("COART_CONFIG_DIR")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "xdg"))
    assert settings_path() == tmp_path / "xdg" / "coart-studio" / "settings.json"
    monkeypatch.delenv("XDG_CONFIG_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert settings_path() == tmp_path / "home" / ".config" / "coart-studio" / "settings.json"


def test_settings_round_trip_with_geometry_bytes(config_home):
    s = AppSettings(window_geometry=b"\x01\xd9\xd0\xcb\x00\x03", autosave_interval_s=30)
    s.add_recent(config_home / "a.coart")
    s.add_recent(config_home / "b.coart")
    s.add_recent(config_home / "a.coart")
    save_settings(s)
    stored = json.loads(settings_path().read_text())
    assert isinstance(stored["window_geometry"], str)  # base64 text, not raw bytes
    back = load_settings()
    assert back == s
    assert back.recent_files == [str(config_home / "a.coart"), str(config_home / "b.coart")]


def test_missing_settings_give_defaults():
    assert load_settings() == AppSettings() and load_settings().set_aside is None


@pytest.mark.parametrize("content", [b"{not json", b"\xff\xfe", b"[1, 2]", b"", b"[" * 100000])
def test_corrupt_settings_are_set_aside_and_defaults_used(config_home, content):
    config_home.mkdir()
    settings_path().write_bytes(content)
    s = load_settings()
    assert s == AppSettings()
    assert s.set_aside is not None and s.set_aside.name.startswith("settings.json.corrupt-")
    assert s.set_aside.read_bytes() == content
    assert not settings_path().exists()
    save_settings(s)  # and the next save starts a fresh, valid file
    assert load_settings().set_aside is None


def test_fields_of_the_wrong_type_fall_back_to_their_defaults(config_home):
    config_home.mkdir()
    settings_path().write_text(json.dumps({
        "recent_files": ["/a.coart", 3, None], "window_geometry": "***not base64***",
        "autosave_interval_s": "often", "last_page": 7}))
    s = load_settings()
    assert s.recent_files == ["/a.coart"] and s.window_geometry is None
    assert s.autosave_interval_s == AppSettings().autosave_interval_s
    assert s.last_page == "capture" and s.set_aside is None


def test_recent_files_are_capped():
    s = AppSettings()
    for i in range(app_settings.MAX_RECENT + 5):
        s.add_recent(f"/p{i}.coart")
    assert len(s.recent_files) == app_settings.MAX_RECENT and s.recent_files[0] == "/p14.coart"


def test_unwritable_settings_raise_a_settings_error(config_home):
    config_home.parent.mkdir(exist_ok=True)
    config_home.write_text("a file where the folder should be")
    with pytest.raises(app_settings.SettingsError, match="could not save the settings"):
        save_settings(AppSettings())


def test_per_user_folders_follow_each_system():
    from pathlib import Path

    from model.userdirs import user_dir
    linux = {"HOME": "/home/a"}
    assert user_dir("config", platform="linux", environ=linux) == Path("/home/a/.config/coart-studio")
    assert user_dir("cache", platform="linux", environ={**linux, "XDG_CACHE_HOME": "/c"}) \
        == Path("/c/coart-studio")
    mac = {"HOME": "/Users/a"}
    assert user_dir("data", platform="darwin", environ=mac) \
        == Path("/Users/a/Library/Application Support/coart-studio")
    assert user_dir("cache", platform="darwin", environ=mac) == Path("/Users/a/Library/Caches/coart-studio")
    win = {"USERPROFILE": "C:/Users/a", "APPDATA": "C:/R", "LOCALAPPDATA": "C:/L"}
    assert user_dir("config", platform="win32", environ=win) == Path("C:/R/coart-studio")
    assert user_dir("cache", platform="win32", environ=win) == Path("C:/L/coart-studio/Cache")
    assert user_dir("data", platform="win32", environ={**win, "COART_DATA_DIR": "/x"}) == Path("/x")
