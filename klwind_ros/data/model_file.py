"""The trained model file: a .npz of plain arrays and a JSON header (no pickles).

Arrays: ``startprob`` (K,), the CSR transition matrix (``transmat_data``,
``transmat_indices``, ``transmat_indptr``), ``means`` (K, D), ``covars`` (K, D) or (K, D, D),
``state_gli`` and ``state_hand_distance_m`` (K,), ``state_occupancy`` (K,) and ``header``, a
0-d unicode array holding the JSON header. The header holds the format and version, the
creation parameters, library versions, data provenance (bags and their checksums), joint
names, rate, limits, scene geometry and the GLI levels. Files are written atomically (a
temporary file renamed into place), never over an existing file unless asked, and loaded
with ``allow_pickle=False`` and checked.
"""
from __future__ import annotations

import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..core.band.scene import scene_from_dict
from ..core.learning.hmm import SparseGaussianHMM
from ..core.robot.joints import RIGHT_ARM
from .profiles import ModelProfile, model_profile

FORMAT = 'klwind_ros.model'
VERSION = 1


@dataclass
class TrainedModel:
    """An HMM, its per-state features and its header."""

    hmm: SparseGaussianHMM
    state_gli: np.ndarray             # (K,) expected GLI per state
    state_hand_distance_m: np.ndarray  # (K,) expected hand distance per state
    state_occupancy: np.ndarray       # (K,) expected samples per state in the training data
    header: dict

    @property
    def n_states(self) -> int:
        return len(self.state_gli)

    @property
    def levels(self) -> dict:
        return self.header['gli_levels']

    @property
    def profile(self) -> ModelProfile:
        """The world profile the trainer wrote (:mod:`klwind_ros.data.profiles`): the world,
        physics and planner settings this model belongs to; the default one, with a note,
        for a file written before profiles."""
        return model_profile(self.header)


def check_writable(path: str | os.PathLike, force: bool = False) -> None:
    """What :func:`save` would refuse, checked before the work that makes the model: not
    .npz, an existing file without ``force``, a folder that cannot be made or written."""
    path = Path(path)
    if path.suffix != '.npz':
        raise ValueError(f'{path}: the model file must end in .npz')
    if path.is_dir():
        raise ValueError(f'{path}: is a folder')
    if path.exists() and not force:
        raise FileExistsError(f'{path}: exists already (use --force to replace it)')
    folder = path.parent.absolute()
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise ValueError(f'{path}: {folder} is not a folder')
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f'{path}: cannot write in {folder}')


def save(model: TrainedModel, path: str | os.PathLike, force: bool = False) -> Path:
    """Write ``model`` to ``path`` atomically; refuse an existing path unless ``force``."""
    path = Path(path)
    if path.suffix != '.npz':
        raise ValueError(f'{path}: a model file must end in .npz')
    if path.exists() and not force:
        raise FileExistsError(f'{path}: exists already (use --force to replace it)')
    hmm = model.hmm
    header = dict(model.header, format=FORMAT, version=VERSION,
                  covariance_type=hmm.covariance_type)
    arrays = {
        'header': np.array(json.dumps(header, sort_keys=True)),
        'startprob': hmm.startprob_, 'transmat_data': hmm.transmat_.data,
        'transmat_indices': hmm.transmat_.indices, 'transmat_indptr': hmm.transmat_.indptr,
        'means': hmm.means_, 'covars': hmm.covars_, 'state_gli': model.state_gli,
        'state_hand_distance_m': model.state_hand_distance_m,
        'state_occupancy': model.state_occupancy}
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix='.' + path.name + '.', suffix='.tmp', dir=path.parent)
    try:
        with os.fdopen(fd, 'wb') as out:
            np.savez_compressed(out, **arrays)
            out.flush()
            os.fsync(out.fileno())
        # mkstemp makes the file 0600; a model file is as readable as any file the user
        # writes (their umask decides)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load(path: str | os.PathLike) -> TrainedModel:
    """Read and check a model file; ValueError names the file and what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f'{path}: no such model file')
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        reason = 'not an .npz of plain arrays' if 'pickle' in str(exc) else str(exc)
        raise ValueError(f'{path}: not a klwind_ros model file ({reason})') from None
    try:
        header = json.loads(str(arrays['header']))
    except (KeyError, json.JSONDecodeError) as exc:
        raise ValueError(f'{path}: no readable header ({exc})') from None
    if not isinstance(header, dict):
        raise ValueError(f'{path}: the header is a JSON {type(header).__name__}, not an object '
                         '(not a klwind_ros model file)')
    if header.get('format') != FORMAT:
        raise ValueError(f'{path}: format {header.get("format")!r} is not {FORMAT!r}')
    if header.get('version') != VERSION:
        raise ValueError(f'{path}: format version {header.get("version")} is not supported '
                         f'(this klwind_ros reads version {VERSION})')
    missing = {'startprob', 'transmat_data', 'transmat_indices', 'transmat_indptr', 'means',
               'covars', 'state_gli', 'state_hand_distance_m', 'state_occupancy'} - set(arrays)
    if missing:
        raise ValueError(f'{path}: arrays missing: {sorted(missing)}')
    _check_header(path, header)
    k = len(arrays['startprob'])
    indices, indptr = arrays['transmat_indices'], arrays['transmat_indptr']
    if indices.size and (indices.min() < 0 or indices.max() >= k):
        raise ValueError(f'{path}: transition indices outside 0..{k - 1}')
    if indptr.shape != (k + 1,) or indptr[0] != 0 or np.any(np.diff(indptr) < 0) \
            or indptr[-1] != len(indices) or len(indices) != len(arrays['transmat_data']):
        raise ValueError(f'{path}: the transition matrix index arrays do not fit {k} states')
    try:
        transmat = sp.csr_matrix((arrays['transmat_data'], indices, indptr), shape=(k, k))
        hmm = SparseGaussianHMM(k, header['covariance_type']).set_params(
            arrays['startprob'], transmat, arrays['means'], arrays['covars'])
    except (ValueError, KeyError) as exc:
        raise ValueError(f'{path}: {exc}') from None
    for name in ('state_gli', 'state_hand_distance_m', 'state_occupancy'):
        if arrays[name].shape != (k,) or not np.all(np.isfinite(arrays[name])):
            raise ValueError(f'{path}: {name} must be {k} finite values')
    return TrainedModel(hmm, arrays['state_gli'], arrays['state_hand_distance_m'],
                        arrays['state_occupancy'], header)


def _check_header(path: Path, header: dict) -> None:
    """The header fields the planner and the tools use: present, of the right type, in range."""
    def number(value) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool) \
            and np.isfinite(value)

    if header.get('covariance_type') not in ('diag', 'full'):
        raise ValueError(f'{path}: header covariance_type must be diag or full')
    if not number(header.get('rate_hz')) or not 0 < header['rate_hz'] <= 100_000:
        raise ValueError(f'{path}: header rate_hz must be a rate in Hz, got '
                         f'{header.get("rate_hz")!r}')
    levels = header.get('gli_levels')
    # double is null for demonstrations that wind once (the physics teacher's)
    if not isinstance(levels, dict) \
            or not all(number(levels.get(n)) for n in ('hooked', 'single')) \
            or not (levels.get('double') is None or number(levels['double'])) \
            or not levels['hooked'] < levels['single'] < (levels.get('double') or np.inf):
        raise ValueError(f'{path}: header gli_levels must give hooked < single < double '
                         f'(double may be null), got {levels!r}')
    span = header.get('hand_distance_range_m')
    if not (isinstance(span, list) and len(span) == 2 and all(number(v) for v in span)
            and 0 <= span[0] <= span[1]):
        raise ValueError(f'{path}: header hand_distance_range_m must be [low, high] in m, got '
                         f'{span!r}')
    if header.get('joint_names') != list(RIGHT_ARM):
        raise ValueError(f'{path}: header joint_names must be the right arm s0..w2')
    if not isinstance(header.get('scene'), dict):
        raise ValueError(f'{path}: header scene missing')
    try:
        scene_from_dict(header['scene'])
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{path}: header scene: {exc}') from None
    if not isinstance(header.get('data'), list):
        raise ValueError(f'{path}: header data (the training bags) missing')
    model_profile(header, str(path))          # a profile the planner cannot run is refused
