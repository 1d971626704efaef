"""Crops and appearance embedders."""
import numpy as np
import pytest

from map_tracking.detection.crops import clip_box, crop
from map_tracking.detection.embedding import (CNN_DIM, CnnEmbedder, FusedEmbedder, HistogramEmbedder,
                                              build_cnn_model, make_embedder)


def two_tone(top, bottom, h=128, w=64, noise=0, seed=0):
    img = np.zeros((h, w, 3), np.uint8)
    img[:h // 2] = top
    img[h // 2:] = bottom
    if noise:
        rng = np.random.default_rng(seed)
        img = np.clip(img.astype(int) + rng.integers(-noise, noise + 1, img.shape), 0, 255).astype(np.uint8)
    return img


# -- crops -----------------------------------------------------------------------------------------------
def test_crop_resizes_the_box_content():
    img = np.zeros((100, 200, 3), np.uint8)
    img[20:60, 50:70] = (255, 0, 0)
    c = crop(img, (50, 20, 70, 60), (10, 20))
    assert c.shape == (20, 10, 3)
    assert np.all(c == (255, 0, 0))


def test_crop_is_clipped_to_the_image_and_none_outside():
    img = np.full((100, 200, 3), 7, np.uint8)
    assert clip_box((-10, -5, 30, 40), 200, 100) == (0, 0, 30, 40)
    assert crop(img, (-10, -5, 30, 40), (8, 8)).shape == (8, 8, 3)
    assert crop(img, (210, 10, 250, 50), (8, 8)) is None
    # Degenerate and inverted boxes keep the pixel(s) they touch.
    assert clip_box((50, 50, 50, 50), 200, 100) == (50, 50, 51, 51)
    assert clip_box((60.2, 40.0, 50.5, 30.0), 200, 100) == (50, 30, 61, 40)
    assert crop(img, (50, 50, 50, 50), (8, 8)).shape == (8, 8, 3)
    assert crop(img, (200, 100, 200, 100), (8, 8)) is None
    assert crop(img, (np.nan, 0, 10, 10), (8, 8)) is None


# -- histogram embedder ----------------------------------------------------------------------------------
def test_histogram_embeddings_are_unit_norm_and_separate_appearance():
    e = HistogramEmbedder()
    red_blue = [two_tone((200, 20, 20), (20, 20, 200), noise=10, seed=s) for s in range(3)]
    blue_red = [two_tone((20, 20, 200), (200, 20, 20), noise=10, seed=s) for s in range(3)]
    green = [two_tone((20, 200, 20), (20, 200, 20), noise=10, seed=s) for s in range(3)]
    emb = e.embed(red_blue + blue_red + green)
    assert emb.shape == (9, e.dim) and emb.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(emb, axis=1), 1.0, atol=1e-5)
    sim = emb @ emb.T
    same = [sim[i, j] for g in (range(0, 3), range(3, 6), range(6, 9)) for i in g for j in g if i != j]
    # Same colours swapped between upper and lower half must differ: the halves are kept apart.
    different = [sim[i, j] for i in range(3) for j in range(3, 9)]
    assert min(same) > 0.8 and max(different) < 0.3


def test_histogram_is_size_invariant_and_empty_list_ok():
    e = HistogramEmbedder()
    a, b = e.embed([two_tone((200, 20, 20), (20, 20, 200)), two_tone((200, 20, 20), (20, 20, 200), 256, 96)])
    assert float(a @ b) == pytest.approx(1.0, abs=1e-5)
    assert e.embed([]).shape == (0, e.dim)


def test_bad_crop_raises_a_clear_error():
    with pytest.raises(ValueError, match='crop 1'):
        HistogramEmbedder().embed([two_tone(0, 0), np.zeros((10, 10), np.uint8)])


# -- CNN embedder ----------------------------------------------------------------------------------------
def test_cnn_missing_weights_file_is_a_clear_error(tmp_path):
    missing = str(tmp_path / 'nope.pth')
    with pytest.raises(FileNotFoundError, match='nope.pth.*histogram'):
        CnnEmbedder(missing)
    with pytest.raises(FileNotFoundError):
        make_embedder('cnn', None)


def test_cnn_loads_weights_and_gives_unit_128d(tmp_path):
    torch = pytest.importorskip('torch')
    torch.manual_seed(0)
    model = build_cnn_model().eval()
    path = tmp_path / 'emb.pth'
    torch.save({'state_dict': {'module.' + k: v for k, v in model.state_dict().items()}}, path)
    e = CnnEmbedder(str(path))
    crops = [two_tone((200, 20, 20), (20, 20, 200)), two_tone((20, 200, 20), (90, 90, 90), 200, 80)]
    emb = e.embed(crops)
    assert emb.shape == (2, CNN_DIM) and e.dim == CNN_DIM
    np.testing.assert_allclose(np.linalg.norm(emb, axis=1), 1.0, atol=1e-5)
    # Same weights from a plain state_dict file give the same output; batch and single calls agree.
    path2 = tmp_path / 'emb_plain.pth'
    torch.save(model.state_dict(), path2)
    np.testing.assert_allclose(CnnEmbedder(str(path2)).embed(crops[:1])[0], emb[0], atol=1e-5)
    # Different crops -> different embeddings.
    assert float(emb[0] @ emb[1]) < 0.9999


def test_cnn_wrong_weights_name_the_keys(tmp_path):
    torch = pytest.importorskip('torch')
    path = tmp_path / 'bad.pth'
    torch.save({'conv.weight': torch.zeros(1)}, path)
    with pytest.raises(ValueError, match='(?s)do not fit.*Missing key'):
        CnnEmbedder(str(path))


def test_make_embedder_choices():
    assert isinstance(make_embedder('histogram'), HistogramEmbedder)
    assert make_embedder('none') is None
    with pytest.raises(ValueError, match='allowed: histogram, cnn, fused, none'):
        make_embedder('resnet')


def test_fused_dot_is_the_weighted_mean_of_the_two_dots(tmp_path):
    torch = pytest.importorskip('torch')
    torch.manual_seed(1)
    path = tmp_path / 'emb.pth'
    torch.save(build_cnn_model().eval().state_dict(), path)
    hist, cnn = HistogramEmbedder(), CnnEmbedder(str(path))
    crops = [two_tone((200, 20, 20), (20, 20, 200)), two_tone((20, 200, 20), (90, 90, 90), 200, 80),
             two_tone((200, 20, 20), (20, 200, 20))]
    h, c = hist.embed(crops), cnn.embed(crops)
    for w in (0.0, 0.3, 1.0):
        f = FusedEmbedder(hist, cnn, w).embed(crops)
        assert f.shape == (3, hist.dim + CNN_DIM) and f.dtype == np.float32
        np.testing.assert_allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-5)
        np.testing.assert_allclose(f @ f.T, w * (h @ h.T) + (1 - w) * (c @ c.T), atol=1e-5)
    # The two parts really differ: the fused distance between crops 0 and 2 lies strictly between them.
    d_h, d_c = 1 - h[0] @ h[2], 1 - c[0] @ c[2]
    f = FusedEmbedder(hist, cnn, 0.5).embed(crops)
    assert abs(d_h - d_c) > 1e-3 and min(d_h, d_c) < 1 - f[0] @ f[2] < max(d_h, d_c)
    assert isinstance(make_embedder('fused', str(path)), FusedEmbedder)
    with pytest.raises(ValueError, match='histogram_weight'):
        FusedEmbedder(hist, cnn, 1.5)
    with pytest.raises(FileNotFoundError):
        make_embedder('fused', None)
