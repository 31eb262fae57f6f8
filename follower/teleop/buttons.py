"""ScriptedButtons: Meshcat's button API without a browser, pressed from code (no pydrake).

:class:`~follower.teleop.keyboard_system.MeshcatKeyboard` reads keys through
``AddButton(name, keycode)`` / ``GetButtonClicks(name)`` and
:class:`~follower.teleop.keyboard_system.MeshcatTeleopStatus` shows lines through
``AddButton`` / ``DeleteButton``. This stand-in implements those three with Meshcat's
semantics (adding a button resets its count; buttons are listed in the order added), so a
teleoperated run can be scripted and reproduced: press between ``Simulator.AdvanceTo`` calls.
"""


class ScriptedButtons:
    """Buttons whose clicks come from :meth:`press`.

    Attributes:
        clicks: button name -> clicks since it was added.
        keycodes: button name -> its key code (``""``: none).
        order: the buttons' names in the order the page would list them.
        adds: how many times a button was added (to count what a page would be sent).
    """

    def __init__(self):
        self.clicks: dict[str, int] = {}
        self.keycodes: dict[str, str] = {}
        self.order: list[str] = []
        self.adds = 0

    def AddButton(self, name: str, keycode: str = "") -> None:
        self.clicks[name] = 0
        self.keycodes.setdefault(name, keycode)
        if name not in self.order:
            self.order.append(name)
        self.adds += 1

    def DeleteButton(self, name: str, strict: bool = True) -> bool:
        if name not in self.clicks:
            if strict:
                raise RuntimeError(f"Meshcat does not have any button named {name}")
            return False
        del self.clicks[name]
        del self.keycodes[name]
        self.order.remove(name)
        return True

    def GetButtonClicks(self, name: str) -> int:
        if name not in self.clicks:
            raise RuntimeError(f"Meshcat does not have any button named {name}")
        return self.clicks[name]

    def press(self, name: str, times: int = 1) -> None:
        """Clicks button ``name`` ``times`` times (as its key would)."""
        self.clicks[name] = self.GetButtonClicks(name) + int(times)
