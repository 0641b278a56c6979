"""Subcommands of the ``usan-gym`` CLI beyond ``run`` and ``bench``.

Each module exposes ``register(subparsers) -> None``, adding its parser with ``set_defaults(func=...)``;
``usan_gym.cli`` lists the modules in ``COMMAND_MODULES``. Heavy imports stay inside the handlers.
"""
