"""Helpers shared by the tests of every layer (FMU harnesses, fuzzing, the C driver,
interop scripts, tools found beside the interpreter)."""
