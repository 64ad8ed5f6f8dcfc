"""``python -m tsloco.bench``."""

from tsloco.bench import main

main()
