"""CLI sub-commands: one module each, every module defines ``register(subparsers)``.

A command module parses arguments and calls the library; it holds no logic of its own.
"""
