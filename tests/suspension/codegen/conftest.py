"""The generated C of the truck, built once for every codegen test."""

import casadi as ca
import pytest

from suspension import TruckModel
from suspension.codegen import compile_c, generate_c


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """The paper's truck as C, compiled once for the C model's and the driver's tests."""
    folder = tmp_path_factory.mktemp("truck_c")
    made = generate_c(folder, compile_driver=True)
    library = folder / "libtruck.so"
    compile_c([folder / "truck_model.c"], library, shared=True)
    load = lambda name: ca.external(name, str(library))
    return {"made": made, "folder": folder, "model": TruckModel(), "load": load}
