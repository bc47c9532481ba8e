import numpy as np
import pytest

from heartkit.errors import FileFormatError
from heartkit.io import atomic_path, read_nifti, write_nifti


def test_atomic_path_leaves_nothing_on_crash(tmp_path):
    target = tmp_path / "x.bin"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("crash")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_nifti_roundtrip_and_truncated(tmp_path):
    a = np.arange(4 * 5 * 6, dtype=np.int16).reshape(4, 5, 6)
    A = np.diag([2.0, 2.0, 2.0, 1.0])
    p = write_nifti(tmp_path / "a.nii.gz", a, A)
    b, B = read_nifti(p)
    assert np.array_equal(a, b) and np.allclose(A, B)
    raw = p.read_bytes()
    (tmp_path / "t.nii.gz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(FileFormatError, match="t.nii.gz"):
        read_nifti(tmp_path / "t.nii.gz")


def test_check_output_file_refuses_before_work(tmp_path):
    from heartkit.errors import InputError, OutputExistsError
    from heartkit.io.atomic import check_output_file

    assert check_output_file(tmp_path / "a.vtp", ".vtp") == tmp_path / "a.vtp"
    with pytest.raises(InputError, match=r"--out: expected a \.vtp file"):
        check_output_file(tmp_path / "a.npz", ".vtp")
    (tmp_path / "a.vtp").write_text("x")
    with pytest.raises(OutputExistsError, match="pass --overwrite"):
        check_output_file(tmp_path / "a.vtp", ".vtp")
    assert check_output_file(tmp_path / "a.vtp", ".vtp", overwrite=True).read_text() == "x"
