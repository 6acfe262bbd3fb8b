"""The built-in cases (each module: PARAMS, scene(p), maybe analyse and monitor); shipped
in the package as mmpc.builtin."""
