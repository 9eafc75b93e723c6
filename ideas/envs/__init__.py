"""This project's environments; importing the package registers them with gymnasium.

``import ideas.envs`` makes ``gym.make("ideas/BlockStack-v0", n_blocks=2, max_episode_steps=100)``,
``gym.make("ideas/AntReach-v0")`` and ``gym.make("ideas/AntFourRooms-v0")`` work from any gymnasium code (time
limits 50, 500 and 500 steps by default; BlockStack with n blocks is meant to run max(50, 50·n) steps).

It also silences one notice gymnasium-robotics prints to stderr at import, about its Adroit hand envs (which
this project does not use), matched by its exact text so that any other notice still shows.
"""

from ideas.envs.registry import register_gymnasium_ids


def _silence_adroit_notice() -> None:
    try:
        import farama_notifications
    except ImportError:
        return
    adroit = getattr(farama_notifications, "GYMNASIUM_ROBOTICS_ADROIT_WARNING", None)
    notices = farama_notifications.notifications.get("gymnasium_robotics", {})
    for version in [v for v, text in notices.items() if text == adroit]:
        del notices[version]


_silence_adroit_notice()
register_gymnasium_ids()
