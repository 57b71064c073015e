"""The keyboard layout of the lander: pygame key names per logical key.

One home for the key map, used by :meth:`sasc.envs.LanderEnv.get_keys_to_action`
(so ``gymnasium.utils.play`` works as is) and available to the human operator.
"""

from __future__ import annotations

#: Logical key -> names of the pygame key constants that press it
#: (``getattr(pygame, name)``): arrows first, then W/A/D.
KEYBOARD = {"up": ("K_UP", "K_w"), "left": ("K_LEFT", "K_a"), "right": ("K_RIGHT", "K_d")}
#: The action while no key is held: main engine off, no side engine.
NOOP = (-1.0, 0.0)
