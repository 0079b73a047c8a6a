# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Each subpackage's face, the one error root, and no private name shared across modules."""

import ast
import importlib
from pathlib import Path
import subprocess
import sys

import pytest

from quadfloat_ros.errors import QuadfloatError
from quadfloat_ros.lazy import lazy_face

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / 'quadfloat_ros'
FACES = [
    'analysis',
    'analysis.plotting',
    'bag',
    'bridge',
    'control',
    'graph',
    'mission',
    'model',
    'params',
    'ros',
    'safety',
    'sim',
    'view',
]
# Faces a pure user imports: none of them may pull in the ROS or plotting stacks.
PURE = [
    'analysis',
    'bag',
    'bridge',
    'control',
    'mission',
    'model',
    'params',
    'safety',
    'sim',
    'view',
]
HEAVY = ('rclpy', 'matplotlib', 'foxglove')


def _python_files() -> list[Path]:
    return sorted(p for p in PKG.rglob('*.py') if '__pycache__' not in p.parts)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


@pytest.mark.parametrize('face', FACES)
def test_every_name_of_a_face_is_importable_from_it(face):
    package = importlib.import_module(f'quadfloat_ros.{face}')
    assert package.__doc__ and len(package.__doc__.strip().splitlines()) == 1
    assert package.__all__, f'{face} has an empty __all__'
    missing = [name for name in package.__all__ if not hasattr(package, name)]
    assert not missing, f'quadfloat_ros.{face}.__all__ names what it cannot give: {missing}'
    assert len(set(package.__all__)) == len(package.__all__)


@pytest.mark.parametrize('face', PURE)
def test_a_pure_face_imports_no_ros_and_no_plotting(face):
    # A fresh interpreter: this one has imported everything already.
    code = (
        f'import sys, quadfloat_ros.{face}; '
        f'print(",".join(m for m in {HEAVY!r} if m in sys.modules))'
    )
    out = subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, timeout=60, check=True
    )
    assert out.stdout.strip() == '', f'import quadfloat_ros.{face} pulled in {out.stdout}'


def test_a_lazy_face_gives_each_name_from_its_module_and_refuses_others():
    names, getattr_, dir_ = lazy_face('quadfloat_ros.model', {'geometry': ['rotation_matrix']})
    from quadfloat_ros.model.geometry import rotation_matrix

    assert names == ['rotation_matrix']
    assert getattr_('rotation_matrix') is rotation_matrix
    assert 'rotation_matrix' in dir_()
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        getattr_('nothing')


def test_a_lazy_face_refuses_a_name_given_by_two_modules():
    with pytest.raises(ValueError, match="'wrap_angle' exported by both geometry and controllers"):
        lazy_face('quadfloat_ros.x', {'geometry': ['wrap_angle'], 'controllers': ['wrap_angle']})


def test_no_private_name_is_imported_across_modules():
    shared = []
    for path in _python_files():
        here = _module_name(path)
        base = here.split('.') if path.name == '__init__.py' else here.split('.')[:-1]
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                stem = base[: len(base) - (node.level - 1)]
                target = '.'.join([*stem, node.module] if node.module else stem)
            else:
                target = node.module or ''
            if target == here or not target.startswith('quadfloat_ros'):
                continue
            shared += [
                f'{here} <- {target}.{a.name}'
                for a in node.names
                if a.name.startswith('_') and not a.name.startswith('__')
            ]
    assert not shared, 'private names used across modules (make them public):\n' + '\n'.join(
        shared
    )


def _error_classes() -> list[tuple[Path, str]]:
    found = []
    for path in _python_files():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and node.name.endswith('Error'):
                found.append((path, node.name))
    return found


def test_every_error_lives_in_an_errors_module_and_is_named_once():
    classes = _error_classes()
    elsewhere = [f'{p.relative_to(ROOT)}: {n}' for p, n in classes if p.name != 'errors.py']
    assert not elsewhere, f'error classes outside an errors.py: {elsewhere}'
    names = [n for _, n in classes]
    assert sorted({n for n in names if names.count(n) > 1}) == []


def test_every_error_derives_from_the_root_and_keeps_its_builtin():
    for path in sorted(PKG.rglob('errors.py')):
        module = importlib.import_module(_module_name(path))
        for name, value in vars(module).items():
            if not (isinstance(value, type) and issubclass(value, Exception)):
                continue
            if value.__module__ != module.__name__:
                continue  # imported, e.g. the root itself
            if value is QuadfloatError or issubclass(value, Warning):
                continue  # the root itself; the bag layer's warnings are not errors
            assert issubclass(value, QuadfloatError), f'{module.__name__}.{name}'
            assert issubclass(value, (ValueError, RuntimeError)), f'{module.__name__}.{name}'


def test_an_error_is_still_caught_as_the_builtin_it_refines():
    from quadfloat_ros.model import FrameError
    from quadfloat_ros.params import ConfigError, MissingKeyError
    from quadfloat_ros.sim import NonFiniteStateError

    with pytest.raises(ValueError, match='prefix'):
        raise FrameError('bad prefix')
    assert issubclass(MissingKeyError, ConfigError)
    assert issubclass(NonFiniteStateError, RuntimeError)
