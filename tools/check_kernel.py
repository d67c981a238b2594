"""Check that the Jupyter kernel named ``python3`` runs *this* interpreter.

papermill (``-k python3``) and nbval resolve the kernel name through
jupyter_client.  Inside a venv, ipykernel ships a kernelspec in
``$VENV/share/jupyter/kernels/python3`` whose argv[0] is the bare word
``python``; jupyter_client replaces a bare ``python``/``python3``/``python3.X``
with ``sys.executable`` of the launching process (here: the venv's python).
A user-level or system-level kernelspec with an absolute path to some other
interpreter would shadow that, so we verify the resolution explicitly.

Exit status 0: OK.  Exit status 1: the spec points elsewhere; the Makefile then
runs ``python -m ipykernel install --sys-prefix --name python3`` and re-checks.
Stdlib + jupyter_client only (jupyter_client comes with ipykernel).
"""

from __future__ import annotations

import os
import sys

KERNEL = sys.argv[1] if len(sys.argv) > 1 else "python3"


def main() -> int:
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        spec = KernelSpecManager().get_kernel_spec(KERNEL)
    except NoSuchKernel:
        print(f"check_kernel: no kernelspec named {KERNEL!r}", file=sys.stderr)
        return 1
    argv0 = spec.argv[0] if spec.argv else ""
    bare = {"python", f"python{sys.version_info[0]}", f"python{sys.version_info[0]}.{sys.version_info[1]}"}
    if argv0 in bare:
        resolved = sys.executable  # what jupyter_client substitutes
    else:
        resolved = argv0
    # Do NOT resolve symlinks: a venv's bin/python is a symlink to the base
    # interpreter, but it is the venv path that selects the venv's site-packages.
    prefix = os.path.abspath(sys.prefix) + os.sep
    ok = os.path.abspath(resolved).startswith(prefix)
    print(
        f"check_kernel: kernel {KERNEL!r} spec at {spec.resource_dir}\n"
        f"check_kernel:   argv[0]={argv0!r} -> {resolved} "
        f"({'inside' if ok else 'OUTSIDE'} {sys.prefix})"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
