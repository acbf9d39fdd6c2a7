"""Contact sheets: a grid of thumbnails a person can look at."""
from __future__ import annotations

import cv2
import numpy as np


def contact_sheet(images: list[np.ndarray], cols: int = 6, thumb_width: int = 212, captions: list[str] | None = None) -> np.ndarray:
    """RGB uint8 images (any size) -> one RGB image, thumbnails in rows of `cols`."""
    thumbs = []
    for i, img in enumerate(images):
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
        h = round(img.shape[0] * thumb_width / img.shape[1])
        t = cv2.resize(img, (thumb_width, h), interpolation=cv2.INTER_AREA)
        if captions:
            cv2.putText(t, captions[i], (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
        thumbs.append(t)
    th = max(t.shape[0] for t in thumbs)
    rows = (len(thumbs) + cols - 1) // cols
    sheet = np.full((rows * (th + 2) + 2, cols * (thumb_width + 2) + 2, 3), 32, np.uint8)
    for i, t in enumerate(thumbs):
        r, c = divmod(i, cols)
        sheet[2 + r * (th + 2):2 + r * (th + 2) + t.shape[0], 2 + c * (thumb_width + 2):2 + c * (thumb_width + 2) + thumb_width] = t
    return sheet
