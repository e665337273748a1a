"""Any frame of a still or a cine loop on request, one at a time (the page's slider jumps).

:func:`pennaview.io.frames.open_frames` streams a loop from its start; the page asks for frame
*k* in any order, so :class:`FrameReader` opens the input once and reads single frames: a
video by seeking (reading on when the next frame is asked for, as during playback), a DICOM or
TIFF stack page by page, a folder file by file. Memory stays at one frame; the caller keeps a
few encoded frames (:class:`pennaview.view.session.ViewSession`).
"""

from __future__ import annotations

import threading
from pathlib import Path

import cv2
import numpy as np

from pennaview.io import dicom as _dicom
from pennaview.io import tiff as _tiff
from pennaview.io.convert import to_grey
from pennaview.io.frames import FrameSource, FrameSourceKind, quiet_ffmpeg
from pennaview.io.reader import load_image

__all__ = ["FrameReader"]


class FrameReader:
    """Random access to the frames of an open :class:`~pennaview.io.frames.FrameSource`.

    The reader opens the file itself, lazily, on the first frame asked for; it outlives
    ``source`` (which may be closed) until :meth:`close`. Thread-safe: one frame is read at
    a time.

    Parameters
    ----------
    source : FrameSource
        The loop (its kind, path, files and header say how to read one frame).

    Attributes
    ----------
    path : Path
        The loop's file or folder.
    kind : FrameSourceKind
        How a frame is read: a video by seeking, a DICOM or TIFF stack page by page, a
        folder file by file.
    n_frames : int or None
        Frames in the loop; ``None`` when the container does not say (some videos).

    Examples
    --------
    >>> import cv2, numpy as np, tempfile, pathlib
    >>> from pennaview.io.frames import open_frames
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for k in range(3):
    ...     _ = cv2.imwrite(str(d / f"f{k}.png"), np.full((8, 8), 40 * k, np.uint8))
    >>> with open_frames(d, fps_hz=10) as src:
    ...     r = FrameReader(src)
    ...     round(float(r.pixels(2).max()) * 255)
    80
    """

    def __init__(self, source: FrameSource) -> None:
        self.path = Path(source.path)
        self.kind = source.kind
        self.n_frames = source.n_frames
        self._files = source.files
        self._header = None
        self._tif = None
        self._cap = None
        self._next = 0  # the video frame the capture reads next
        self._lock = threading.Lock()  # one reader, requests from several threads

    def pixels(self, index: int) -> np.ndarray:
        """Frame ``index`` as grey float32 (rows, cols) in 0..1.

        A video is read on from the frame last read when ``index`` is the next one, and
        seeks otherwise (exact for intra-coded streams, close to it for the others).

        Parameters
        ----------
        index : int
            0-based frame number.

        Returns
        -------
        ndarray, shape (rows, cols), float32
            Intensities in 0..1, row 0 at the top of the image.

        Raises
        ------
        IndexError
            No such frame (negative, past ``n_frames``, or past a video's real end).
        ImageReadError
            The frame cannot be decoded.
        """
        if index < 0 or (self.n_frames is not None and index >= self.n_frames):
            raise IndexError(f"frame {index} is not in the loop ({self.n_frames} frames)")
        with self._lock:
            if self.kind is FrameSourceKind.VIDEO:
                return self._video(index)
            if self.kind is FrameSourceKind.DICOM:
                if self._header is None:
                    self._header = _dicom.read_header(self.path, source=str(self.path))
                return _dicom.read_frame(self.path, self._header, index, source=f"{self.path}[{index}]")
            if self.kind is FrameSourceKind.TIFF_STACK:
                if self._tif is None:
                    self._tif = _tiff.open_tiff(self.path, source=str(self.path))
                return _tiff.read_page(self._tif, index, source=f"{self.path}[{index}]")
            files = self._files or []
            if index >= len(files):
                raise IndexError(f"frame {index} is not in the loop ({len(files)} frames)")
            return load_image(files[index]).pixels

    def _video(self, index: int) -> np.ndarray:
        if self._cap is None:
            quiet_ffmpeg()
            self._cap = cv2.VideoCapture(str(self.path))
            self._next = 0
        if index != self._next:
            # Seeking is exact for intra-coded streams and close to it for the others; reading
            # on from the frame just shown keeps playback smooth.
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, bgr = self._cap.read()
        if not ok or bgr is None:
            self._next = -1
            raise IndexError(f"frame {index} could not be read from {self.path.name} (past its end?)")
        self._next = index + 1
        return to_grey(bgr, channel_order="bgr", source=f"{self.path}[{index}]")

    def close(self) -> None:
        """Release the video capture or TIFF file (a later :meth:`pixels` opens it again)."""
        with self._lock:
            if self._cap is not None:
                self._cap.release()
                self._cap = None
            if self._tif is not None:
                self._tif.close()
                self._tif = None
