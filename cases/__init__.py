"""The built-in cases (each module: PARAMS, scene(**params), maybe analyse and monitor); shipped
in the package as mmpc.builtin."""
