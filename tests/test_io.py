"""Bad input gets a clear error naming the file and the problem."""
import gzip

import numpy as np
import pytest

from skelrepro.data.io import DataError, find_motion_file, read_motion_file

ROW = ",".join(["0.5"] * 5)


def write(path, text, gz=False):
    path.write_bytes(gzip.compress(text.encode()) if gz else text.encode())
    return path


def test_reads_plain_and_gzip_identically(tmp_path):
    text = "\n".join([ROW, ROW.replace("0.5", "-1.25")]) + "\n"
    a = read_motion_file(write(tmp_path / "a.txt", text), 5)
    b = read_motion_file(write(tmp_path / "b.txt.gz", text, gz=True), 5)
    assert a.shape == (2, 5) and a.dtype == np.float64
    np.testing.assert_array_equal(a, b)
    assert a[1, 0] == -1.25


@pytest.mark.parametrize("name,text,gz,message", [
    ("empty.txt", "", False, "empty file"),
    ("blank.txt.gz", "\n\n", True, "empty file"),
    ("short.txt", f"{ROW}\n0.5,0.5\n", False, "line 2 has 2 values, expected 5 (truncated file?)"),
    ("wide.txt", f"{ROW},1.0\n{ROW},1.0\n", False, "line 1 has 6 values, expected 5"),
    ("ragged.txt", f"{ROW}\n{ROW},1\n{ROW}\n", False, "line 2 has 6 values, expected 5"),
    ("nan.txt", f"{ROW}\n0.5,nan,0.5,0.5,0.5\n", False, "line 2 contains NaN or inf"),
    ("inf.txt.gz", f"inf,{ROW[4:]}\n", True, "line 1 contains NaN or inf"),
    ("word.txt", f"{ROW}\n0.5,abc,0.5,0.5,0.5\n", False, "line 2: unparsable value 'abc'"),
])
def test_bad_content(tmp_path, name, text, gz, message):
    path = write(tmp_path / name, text, gz)
    with pytest.raises(DataError) as err:
        read_motion_file(path, 5)
    assert str(path) in str(err.value) and message in str(err.value)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(DataError, match="file not found"):
        read_motion_file(tmp_path / "nope.txt", 5)
    with pytest.raises(DataError, match="not a regular file"):
        read_motion_file(tmp_path, 5)


def test_not_gzip_and_truncated_gzip(tmp_path):
    with pytest.raises(DataError, match="not a gzip file"):
        read_motion_file(write(tmp_path / "plain.txt.gz", ROW), 5)
    blob = gzip.compress(((ROW + "\n") * 200).encode())
    (tmp_path / "cut.txt.gz").write_bytes(blob[: len(blob) // 2])
    with pytest.raises(DataError, match="truncated or corrupt gzip"):
        read_motion_file(tmp_path / "cut.txt.gz", 5)


def test_binary_garbage(tmp_path):
    (tmp_path / "bin.txt").write_bytes(b"\x00\xff\xfe" * 10)
    with pytest.raises(DataError, match="not a text file"):
        read_motion_file(tmp_path / "bin.txt", 5)


@pytest.mark.parametrize("row,message", [
    ("0.5,0.5,0.5,7.0,0.5", "line 2, column 4: exponential-map value 7 is outside +-6.28319"),
    ("0.5,2e6,0.5,0.5,0.5", "line 2, column 2: root translation value 2e+06 is outside +-100000"),
])
def test_values_no_motion_file_holds(tmp_path, row, message):
    path = write(tmp_path / "odd.txt", f"{ROW}\n{row}\n")
    with pytest.raises(DataError) as err:
        read_motion_file(path, 5)
    assert str(path) in str(err.value) and message in str(err.value)


def test_plain_and_gzip_copies_of_one_sequence(tmp_path):
    text = f"{ROW}\n{ROW}\n"
    write(tmp_path / "walking_1.txt", text)
    write(tmp_path / "walking_1.txt.gz", text, gz=True)
    assert find_motion_file(tmp_path / "walking_1") == tmp_path / "walking_1.txt"  # same: fine
    write(tmp_path / "walking_1.txt.gz", text.replace("0.5", "0.6", 1), gz=True)
    with pytest.raises(DataError, match="walking_1.txt and .*walking_1.txt.gz: two files for one "
                                        "sequence with different contents"):
        find_motion_file(tmp_path / "walking_1")
