"""Sub-commands of the ``dlmkit`` command line; each module has ``add_parser`` and ``run``."""

import argparse


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default once, and only when it has one (not "(default: None)")."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default is None or action.default is False or "default" in text:
            return text
        return super()._get_help_string(action)


def build_dlm_of(path: str, m, **options):
    """``build_dlm`` for a command: an error about the map's DLM names the map file."""
    from ..dlm import build_dlm
    from ..errors import DlmkitError, MapError

    try:
        return build_dlm(m, **options)
    except MapError:
        raise
    except DlmkitError as e:
        if str(e).startswith(str(path)):
            raise
        raise type(e)(f"{path}: {e}") from None
