"""Bad input to the report: one message naming the file, where in it, the value and the rule."""


class ReportInputError(Exception):
    """A results file, log or option the report cannot use (exit code 2).

    str() reads like the toolkit's own errors: "FILE: /runs/0/metrics: missing key 'axes'".
    """

    def __init__(self, file, pointer, message):
        self.file = file
        self.pointer = pointer
        self.message = message
        where = f"{file}: {pointer}: " if pointer else f"{file}: "
        super().__init__(where + message)
