"""``python -m tflsim.cli``: the ``tflsim`` command."""

from tflsim.cli import main

raise SystemExit(main())
