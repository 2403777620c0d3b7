"""Runtime stage of lieavg: build, integrate, analyse, CLI. Never imports SymPy on a hot path."""
