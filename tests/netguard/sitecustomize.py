"""Loaded by every Python process that has this folder on its PYTHONPATH (a notebook's kernel in the tests).

With ``HEARTKIT_NETGUARD=1`` it installs the socket guard of ``netguard.py``: see that module.
"""

import os

if os.environ.get("HEARTKIT_NETGUARD", "0") not in ("", "0"):
    import netguard

    netguard.install()
