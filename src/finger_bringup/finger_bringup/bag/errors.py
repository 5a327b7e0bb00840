"""The bag errors: every message names the bag, file or topic concerned."""
from __future__ import annotations

from finger_core.errors import FingerError


class BagError(FingerError):
    """A bag cannot be written, read or recovered; the message names the bag or topic."""


class BagExistsError(BagError, FileExistsError):
    """The output bag directory exists already; bags are never overwritten."""


class BagFullError(BagError):
    """The disk filled up (ENOSPC/EDQUOT) while writing a bag.

    By the time it is raised the writer has closed the file at its last complete chunk
    (``finalized`` True: summary and metadata.yaml written from the space it had reserved)
    or, if even that failed, left it cut at that chunk for ``recover --output``.
    """

    def __init__(self, message: str, *, free_bytes: int, finalized: bool, messages: int):
        super().__init__(message)
        self.free_bytes = free_bytes
        self.finalized = finalized
        self.messages = messages
