"""The models opened up (models/anatomy.py): the counts by formula are the models' own, and
the products of one step are the ones its equations name, with the shapes they give."""
from __future__ import annotations

import torch

from skelrepro.models import anatomy
from skelrepro.models.crnn import CRNN, VARIANTS
from skelrepro.models.merging import VARIANTS as MERGING
from skelrepro.models.merging import Merging
from skelrepro.models.skelnet import VARIANTS as SKELNET
from skelrepro.models.skelnet import StackedSkelNet


def test_the_counts_by_formula_are_the_models():
    for table in (anatomy.crnn_parameters(VARIANTS["crnn"], 54),
                  anatomy.merging_parameters(MERGING["merging"], 10, 54),
                  anatomy.skelnet_parameters("skelnet", "h36m")):
        total = table.set_index(table.columns[0])[table.columns[-1]]
        assert total.iloc[-1] == total.iloc[-2], table  # formula == counted


def test_one_crnn_frame_makes_the_five_products_of_its_equations():
    c = VARIANTS["crnn"]
    model = CRNN(c, 54, torch.Generator().manual_seed(0)).eval()
    trace = anatomy.product_shapes(model, lambda: model.predict(torch.randn(16, 10, 54), 1))
    assert list(trace["weight"]) == ["w_g", "w_c", "w_p", "w_1", "w_2"]
    assert list(trace["output"]) == [(16, 2 * c.hidden), (16, c.hidden), (16, c.projection),
                                     (16, c.fc), (16, 54)]
    assert trace["input"].iloc[0] == (16, 54 + c.hidden)  # [x; h]
    two = anatomy.product_shapes(model, lambda: model.predict(torch.randn(16, 10, 54), 2))
    assert len(two) == 2 * len(trace)  # one set a predicted frame


def test_a_merge_makes_one_product_a_layer_on_the_flattened_prediction():
    held = lambda observed, t: observed[:, -1:].repeat(1, t, 1)  # noqa: E731
    model = Merging(MERGING["merging"], 10, 54, torch.Generator().manual_seed(0), (held, held)).eval()
    trace = anatomy.product_shapes(model, lambda: model.predict(torch.randn(16, 10, 54), 10))
    widths = (540, *MERGING["merging"].widths, 540)
    assert list(trace["input"]) == [(16, w) for w in widths[:-1]]
    assert list(trace["output"]) == [(16, w) for w in widths[1:]]


def test_the_skelnet_trace_names_every_layer_call():
    model = StackedSkelNet(SKELNET["skelnet"], "h36m", 1, [torch.Generator().manual_seed(0)])
    trace = anatomy.skelnet_shapes(model, torch.randn(1, 16, 50, model.dim))
    assert list(trace["layer"]) == ["observed", "1", "2", "3", "s", "prediction (+ x)"]
    window = torch.randn(1, 16, 50, model.dim)
    products = anatomy.product_shapes(model, lambda: model.eval().rollout(window, 1))
    assert list(products["weight"]) == ["w1", "w2", "w3", "ws"]
