"""The exceptions of the evsim package."""


class EvsimError(Exception):
    """A run could not be made: a wrong argument, a missing file, a failed tool."""


class FmuError(EvsimError):
    """An FMU refused a call or failed: the message is the FMU's own (what it logged for that
    call), prefixed with the instance. `instance`, `call` and `status` (the fmi2Status name)
    say where; `messages` holds everything the FMU logged as an error for that call."""

    def __init__(self, message, instance=None, call=None, status=None, messages=()):
        super().__init__(message)
        self.instance = instance
        self.call = call
        self.status = status
        self.messages = list(messages)
