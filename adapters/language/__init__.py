"""Language in: commands and questions in English become KB queries (see ``parser.py``)."""

from .parser import CommandParser, LanguageError, Parse, Unknown, parse_command

__all__ = ["CommandParser", "LanguageError", "Parse", "Unknown", "parse_command"]
