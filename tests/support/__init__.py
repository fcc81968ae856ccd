"""Helpers shared by the tests of every layer (FMU harnesses, fuzzing, the C driver,
interop scripts, tools found beside the interpreter, the command line in a process,
local Dask clusters, run stores, scenario text, the dive reference, the KitePlant
outputs compared)."""
