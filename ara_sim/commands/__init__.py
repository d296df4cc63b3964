"""Sub-commands of `ara-sim`, one module each, each with `register(subparsers)`."""
