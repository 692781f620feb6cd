import os
import sys

from .cli import main

try:
    code = main()
    sys.stdout.flush()
except BrokenPipeError:
    # the reader of our output went away (``python -m harness cases | head -1``): not an error of
    # the command; silence the flush at exit and end as a process killed by SIGPIPE would
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    code = 141
sys.exit(code)
