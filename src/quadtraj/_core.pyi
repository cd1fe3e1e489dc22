# Type stub of the compiled extension (cpp/, built by pip into the package). Its functions
# take and return float64 numpy arrays and floats; they are left untyped (Any) here so that
# this stub never disagrees with the bindings as they change.
from typing import Any

def __getattr__(name: str) -> Any: ...
