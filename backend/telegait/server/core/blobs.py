"""Recording blobs: one interface, a local folder (embedded) or an S3-compatible store.

Chosen by ``TELEGAIT_SERVER__BLOB_URL``: ``file:///path`` or ``s3://bucket/prefix`` (with
``TELEGAIT_SERVER__S3_ENDPOINT_URL`` for MinIO; credentials from the usual AWS variables).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Protocol
from urllib.parse import unquote, urlparse


class BlobNotFoundError(KeyError):
    """Raised when a blob key does not exist."""


class BlobStore(Protocol):
    def put_bytes(self, key: str, data: bytes) -> None: ...
    def get_bytes(self, key: str) -> bytes: ...
    def upload_file(self, key: str, path: Path) -> None: ...
    def download_file(self, key: str, path: Path) -> None: ...
    def exists(self, key: str) -> bool: ...
    def delete(self, key: str) -> None: ...


def _check_key(key: str) -> str:
    if not key or key.startswith("/") or ".." in key.split("/"):
        raise ValueError(f"invalid blob key {key!r}")
    return key


class LocalBlobStore:
    """Blobs as files under ``root``; writes are atomic (temporary file, then rename)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        return self.root / _check_key(key)

    def _write(self, key: str, write) -> None:
        dest = self._path(key)
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=".tmp-")
        try:
            with os.fdopen(fd, "wb") as f:
                write(f)
            os.replace(tmp, dest)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def put_bytes(self, key: str, data: bytes) -> None:
        self._write(key, lambda f: f.write(data))

    def get_bytes(self, key: str) -> bytes:
        try:
            return self._path(key).read_bytes()
        except FileNotFoundError:
            raise BlobNotFoundError(key) from None

    def upload_file(self, key: str, path: Path) -> None:
        with open(path, "rb") as src:
            self._write(key, lambda f: shutil.copyfileobj(src, f, 1 << 20))

    def download_file(self, key: str, path: Path) -> None:
        try:
            shutil.copyfile(self._path(key), path)
        except FileNotFoundError:
            raise BlobNotFoundError(key) from None

    def exists(self, key: str) -> bool:
        return self._path(key).is_file()

    def delete(self, key: str) -> None:
        self._path(key).unlink(missing_ok=True)


class S3BlobStore:
    """Blobs as objects ``prefix/key`` in one bucket (created on first use if missing)."""

    def __init__(self, bucket: str, prefix: str, endpoint_url: str | None, region: str) -> None:
        import boto3
        from botocore.config import Config

        self.bucket, self.prefix = bucket, prefix.strip("/")
        self.client = boto3.client(
            "s3",
            endpoint_url=endpoint_url,
            region_name=region,
            config=Config(retries={"max_attempts": 5, "mode": "standard"}),
        )
        self._ensure_bucket()

    def _ensure_bucket(self) -> None:
        from botocore.exceptions import ClientError

        try:
            self.client.head_bucket(Bucket=self.bucket)
        except ClientError:
            try:
                self.client.create_bucket(Bucket=self.bucket)
            except ClientError as exc:  # created concurrently by another process
                if exc.response["Error"]["Code"] not in ("BucketAlreadyOwnedByYou",):
                    raise

    def _key(self, key: str) -> str:
        key = _check_key(key)
        return f"{self.prefix}/{key}" if self.prefix else key

    def _missing(self, exc: Exception) -> bool:
        code = getattr(exc, "response", {}).get("Error", {}).get("Code")
        return code in ("404", "NoSuchKey", "NotFound")

    def put_bytes(self, key: str, data: bytes) -> None:
        self.client.put_object(Bucket=self.bucket, Key=self._key(key), Body=data)

    def get_bytes(self, key: str) -> bytes:
        from botocore.exceptions import ClientError

        try:
            return self.client.get_object(Bucket=self.bucket, Key=self._key(key))["Body"].read()
        except ClientError as exc:
            if self._missing(exc):
                raise BlobNotFoundError(key) from None
            raise

    def upload_file(self, key: str, path: Path) -> None:
        self.client.upload_file(str(path), self.bucket, self._key(key))

    def download_file(self, key: str, path: Path) -> None:
        from botocore.exceptions import ClientError

        try:
            self.client.download_file(self.bucket, self._key(key), str(path))
        except ClientError as exc:
            if self._missing(exc):
                raise BlobNotFoundError(key) from None
            raise

    def exists(self, key: str) -> bool:
        from botocore.exceptions import ClientError

        try:
            self.client.head_object(Bucket=self.bucket, Key=self._key(key))
            return True
        except ClientError as exc:
            if self._missing(exc):
                return False
            raise

    def delete(self, key: str) -> None:
        self.client.delete_object(Bucket=self.bucket, Key=self._key(key))


def open_blob_store(url: str, endpoint_url: str | None = None, region: str = "us-east-1"):
    """The blob store of ``url`` (``file:///...`` or ``s3://bucket/prefix``)."""
    parsed = urlparse(url)
    if parsed.scheme == "file":
        return LocalBlobStore(Path(unquote(parsed.path)))
    if parsed.scheme == "s3":
        return S3BlobStore(parsed.netloc, parsed.path, endpoint_url, region)
    raise ValueError(f"blob_url must start with file:// or s3://, got {url!r}")


class LocalCopies:
    """Blobs downloaded once into a temporary folder and reused: the newest ``max_files``
    (the viewer asks for many frames of one recording, each a seek into the same file)."""

    def __init__(self, blobs: BlobStore, max_files: int = 4) -> None:
        import itertools
        import threading
        from collections import OrderedDict

        self.blobs, self.max_files = blobs, max_files
        self._dir = tempfile.TemporaryDirectory(prefix="telegait-blobs-")
        self._paths: OrderedDict[str, Path] = OrderedDict()
        self._lock = threading.Lock()
        self._names = itertools.count()

    def path(self, key: str) -> Path:
        """A local file with the blob's bytes (BlobNotFoundError when it does not exist)."""
        with self._lock:
            if key in self._paths:
                self._paths.move_to_end(key)
                return self._paths[key]
            dest = Path(self._dir.name) / f"{next(self._names)}-{Path(key).name}"
            self.blobs.download_file(_check_key(key), dest)
            self._paths[key] = dest
            while len(self._paths) > self.max_files:
                # a reader still holding the evicted file keeps its open handle (POSIX)
                self._paths.popitem(last=False)[1].unlink(missing_ok=True)
            return dest
