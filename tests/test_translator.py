import random

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from robotask.core.attributes import THREE, TWO
from robotask.core.expr import parse_valid
from robotask.core.language.corpus import NO_PREFERENCE, build_corpus, noise, typo
from robotask.core.language.lexicon import WordChecker, within_one_edit
from robotask.core.language.model import EOS, N_BYTE_IDS, Translator, TranslatorConfig, encode_text
from robotask.core.language.training import build_t5, generate, input_tensors, train_translator


def test_corpus_targets_are_canonical_and_templates_held_out(world):
    voc = {"two": TWO, "three": THREE}[world]
    train, held = build_corpus(voc, 0, 3000, 500)
    for e in train + held:
        if e.target != NO_PREFERENCE:
            assert str(parse_valid(e.target, voc)) == e.target
    assert {e.family for e in train} >= {"full", "partial", "answer", "disjunction", "negation"}
    train_texts = {e.text.strip().lower() for e in train}
    assert sum(e.text.strip().lower() in train_texts for e in held) < 0.2 * len(held)


def test_typos_are_one_edit():
    rng = random.Random(0)
    for _ in range(200):
        assert within_one_edit(typo("purple", rng), "purple")
    assert noise("pick up the ball", random.Random(1))


def test_unknown_words_are_named():
    checker = WordChecker(THREE)
    assert checker.unknown("pick up the orange ball") == ["orange"]
    assert checker.unknown("the wooden key") == ["wooden"]
    assert checker.unknown("xyzzy") == ["xyzzy"]
    assert checker.unknown("the purple key") == ["purple"]  # purple is a colour of the two-attribute world only
    assert checker.unknown("pikc up the bleu ball") == []
    assert WordChecker(TWO).unknown("the pink ball") == ["pink"]
    assert "orange" in checker.message(["orange"]) and "--world" not in checker.message(["orange"])
    assert "add --world three" in WordChecker(TWO).message(WordChecker(TWO).unknown("the metal ball"))
    assert "add --world two" in checker.message(checker.unknown("the purple key"))


def test_byt5_ids():
    assert encode_text(" Hi") == [ord("h") + 3, ord("i") + 3, EOS]


def test_constrained_decoding_never_leaves_the_world():
    config = TranslatorConfig(world="three", d_model=32, d_ff=32, num_layers=1, num_decoder_layers=1)
    model = build_t5(config, THREE)
    translator = Translator(model, THREE, {"metrics": {}})
    for symbols, _ in translator.decode(["pick up the red ball", "xyz", "purple grey key"]):
        assert all(s in translator.symbols for s in symbols)
    logits = np.random.default_rng(0).standard_normal((2, model.config.vocab_size)).astype(np.float32)
    allowed = np.unique(np.nonzero(np.isfinite(translator.constrained_logits(logits)))[1]).tolist()
    assert set(allowed) == {EOS, *range(N_BYTE_IDS, N_BYTE_IDS + len(translator.symbols))}


def test_named_tokens_follow_the_words_typos_included_but_not_other_known_words():
    checker = WordChecker(TWO)
    assert checker.named_tokens("grab the gray balls") == {"pickup_grey", "pickup_ball"}  # 'grab' is no 'gray'
    assert checker.named_tokens("the bleu boxes") == {"pickup_blue", "pickup_box"}
    assert checker.named_tokens("either will do") == set()


def test_every_corpus_target_meets_the_decoding_constraints(world):
    """The decoder's constraints never rule out a right answer of the corpus, typos included: the target uses only
    tokens its text names, accounts for every attribute word, and uses NOT and OR only where a word asks for them."""
    voc = {"two": TWO, "three": THREE}[world]
    checker = WordChecker(voc)
    train, held = build_corpus(voc, 3, 3000, 500)
    for e in train + held:
        if e.target == NO_PREFERENCE:
            assert not checker.named_tokens(e.text), e
            continue
        symbols = e.target.replace("(", " ").replace(")", " ").split()
        tokens = {s for s in symbols if s.startswith("pickup_")}
        assert tokens <= checker.named_tokens(e.text), e
        assert all(group & tokens for group in checker.named_groups(e.text)), e
        assert {s for s in symbols if s in ("NOT", "OR")} <= checker.operators(e.text), e


def test_attribute_words_and_operator_words():
    checker = WordChecker(TWO)
    assert checker.named_groups("the gren ball") == [
        frozenset({"pickup_green", "pickup_grey"}),
        frozenset({"pickup_ball"}),
    ]
    assert checker.named_groups("i ned the key") == [frozenset({"pickup_key"})]  # 'ned' may be 'need'
    assert checker.operators("the red ball") == set()
    assert checker.operators("anything othr than a key") == {"NOT"}
    assert checker.operators("I don't want the red or the blue one") == {"NOT", "OR"}
    assert checker.operators("the key then") == set()  # 'then' is a word of its own, not a typo of 'than'
    assert checker.operators("box thank you") == set()  # 'thank' may be 'thanks' as well as 'than'
    assert checker.operators("a ball that isnt red") == {"NOT"}


@settings(max_examples=30, deadline=None)
@given(
    st.integers(0, 2**31),
    st.sampled_from(
        [
            "pick up the red ball",
            "either",
            "the bleu or green key",
            "anything but a box",
            "the grey one",
            "xyz",
            "the red or blue ball that is not a key",
        ]
    ),
)
def test_constrained_decoding_ends_in_an_expression_of_the_named_tokens(seed, text):
    """Whatever the scores, decoding ends in a parsable expression (or ANY) of the tokens the text names, each once."""
    torch.manual_seed(seed)
    translator = _tiny_translator()
    named = translator.words.named_tokens(text)
    gen = torch.Generator().manual_seed(seed)

    def random_choice(logp: torch.Tensor):
        nxt = torch.distributions.Categorical(logits=logp + 3 * torch.randn(logp.shape, generator=gen)).sample()
        return nxt, logp.gather(-1, nxt[:, None])[:, 0]

    ids, mask = input_tensors(translator, [text] * 4)
    for symbols in generate(translator, ids, mask, random_choice, [text] * 4)[0]:
        if symbols == ["ANY"]:
            continue
        expr = parse_valid(" ".join(symbols), TWO)
        tokens = [s for s in symbols if s.startswith("pickup_")]
        assert set(tokens) <= named and len(tokens) == len(set(tokens)) and str(expr)
        assert all(group & set(tokens) for group in translator.words.named_groups(text))
        assert {s for s in symbols if s in ("NOT", "OR")} <= translator.words.operators(text)
        assert "( pickup_" not in " ".join(symbols) or any(op in symbols for op in ("AND", "OR"))


def test_rl_sampling_keeps_only_the_grounding_rules():
    """Fine-tuning may still sample the mistakes the inference rules rule out, and is penalised for them."""
    translator = _tiny_translator()
    text = "the red ball"
    grounding, full = translator.prefix(text, "grounding"), translator.prefix(text)
    assert {"NOT", "("} <= grounding.kinds() and full.kinds() == {"token"}
    for prefix in (grounding, full):
        prefix.push("token", prefix.tokens()[0])
    assert "EOS" in grounding.kinds() and "EOS" not in full.kinds()  # the other attribute word is still unmet


def _tiny_translator() -> Translator:
    config = TranslatorConfig(world="two", d_model=32, d_ff=32, num_layers=1, num_decoder_layers=1)
    return Translator(build_t5(config, TWO), TWO, {"metrics": {}})


def test_tiny_training_run_saves_and_loads(tmp_path):
    config = TranslatorConfig(
        world="two",
        d_model=32,
        d_ff=64,
        num_layers=1,
        num_decoder_layers=1,
        n_train=300,
        n_held_out=50,
        steps=20,
        rl_steps=2,
        batch_size=16,
        rl_batch_size=8,
        n_grammar=140,
        n_grammar_held_out=70,
    )
    translator = train_translator(config)
    m = translator.manifest
    assert m["corpus_seed"] == 0 and 0 <= m["metrics"]["held_out_exact_match"] <= 1
    assert 0 <= m["metrics"]["grammar_held_out_exact_match"] <= 1 and m["metrics"]["grammar_held_out_examples"] == 70
    table = m["metrics"]["agreement_table"]
    assert [row["threshold"] for row in table] == sorted(row["threshold"] for row in table)
    assert all(row["examples"] >= 110 and row["wrong"] <= row["acted"] <= row["differing"] for row in table)
    assert m["metrics"]["agreement_threshold"] in [row["threshold"] for row in table]
    translator.save(tmp_path / "t")
    loaded = Translator.load(tmp_path / "t", "two")
    assert loaded.agreement_threshold == m["metrics"]["agreement_threshold"]
    texts = ["pick up the ball", "the red one", "grab a grey key"]
    for (a, ca), (b, cb) in zip(loaded.decode(texts), translator.decode(texts)):
        assert a == b and ca == pytest.approx(cb, abs=1e-4)
    tr = loaded.translate("the orange ball")
    assert not tr.ok and "'orange'" in tr.error and tr.as_json()["expression"] is None
    with pytest.raises(ValueError, match="not three"):
        Translator.load(tmp_path / "t", "three")


def test_a_local_pretrained_checkpoint_loads(tmp_path):
    from transformers import ByT5Tokenizer, T5Config, T5ForConditionalGeneration

    from robotask.core.language.model import output_symbols

    tokenizer = ByT5Tokenizer(extra_ids=0)
    tokenizer.add_tokens(list(output_symbols(TWO)))
    model = T5ForConditionalGeneration(
        T5Config(
            vocab_size=len(tokenizer),
            d_model=16,
            d_kv=4,
            d_ff=16,
            num_layers=1,
            num_decoder_layers=1,
            num_heads=2,
            decoder_start_token_id=0,
        )
    )
    model.save_pretrained(tmp_path / "ckpt")
    tokenizer.save_pretrained(tmp_path / "ckpt")
    translator = Translator.from_pretrained(tmp_path / "ckpt", "two")
    for symbols, _ in translator.decode(["pick up the red ball"]):
        assert all(s in output_symbols(TWO) for s in symbols)
    with pytest.raises(ValueError, match="no checkpoint"):
        Translator.from_pretrained(tmp_path / "missing", "two")


def test_t5_lite_equals_transformers():
    from robotask.core.language.t5_arrays import T5Arrays
    from robotask.core.language.t5_lite import T5Lite, lite_config

    torch.manual_seed(0)
    model = build_t5(TranslatorConfig(d_model=32, d_ff=64, num_layers=2, num_decoder_layers=2), TWO).eval()
    with torch.no_grad():
        for p in model.parameters():
            p.add_(torch.randn_like(p) * 0.1)
    lite = T5Lite(dict(model.state_dict()), lite_config(model.config))
    ids = torch.randint(3, 200, (3, 11))
    mask = torch.ones_like(ids)
    mask[1, 7:], ids[1, 7:] = 0, 0
    dec = torch.randint(0, model.config.vocab_size, (3, 5))
    with torch.no_grad():
        enc = model.get_encoder()(input_ids=ids, attention_mask=mask)
        ref = model(encoder_outputs=enc, attention_mask=mask, decoder_input_ids=dec).logits
    assert torch.allclose(lite.logits(lite.encode(ids, mask), mask, dec), ref, atol=1e-4)
    # and the numpy pass, on the same weights as arrays
    arrays = T5Arrays({k: v.numpy() for k, v in model.state_dict().items()}, lite_config(model.config))
    got = arrays.logits(arrays.encode(ids.numpy(), mask.numpy()), mask.numpy(), dec.numpy())
    assert np.allclose(got, ref.numpy(), atol=1e-4)


def test_grammar_families_are_canonical_decodable_and_held_out(world):
    """The grammar's requests: canonical targets the decoder's rules admit, every family present, each target
    naming a base task at most once, and held-out templates that training never uses."""
    from robotask.core.language.compositional import FAMILIES, HEDGES
    from robotask.core.language.grammar_corpus import decodable, grammar_examples

    voc = {"two": TWO, "three": THREE}[world]
    checker = WordChecker(voc)
    train, held = grammar_examples(voc, 0, 1400), grammar_examples(voc, 1, 700, held_out=True)
    assert {e.family for e in train} == {e.family for e in held} == set(FAMILIES)
    for e in train + held:
        assert str(parse_valid(e.target, voc)) == e.target, e
        tokens = [s for s in e.target.replace("(", " ").replace(")", " ").split() if s.startswith("pickup_")]
        assert len(tokens) == len(set(tokens)), e
        assert decodable(checker, e.text, e.target), e
    for family in (*FAMILIES.values(), HEDGES):
        assert not set(family.train) & set(family.held_out)


def test_grammar_families_mean_what_the_reader_reads(world):
    """The grammar's training requests mean to the reader what their targets say (the two readings are taught one
    grammar); typos leave a few apart."""
    from robotask.core.language.grammar_corpus import grammar_examples
    from robotask.core.language.reader import Reader
    from robotask.core.resolve import truth_table

    voc = {"two": TWO, "three": THREE}[world]
    checker = WordChecker(voc)
    reader = Reader(voc, checker.known, checker.foreign)
    examples = grammar_examples(voc, 5, 700)
    readings = [reader.read(e.text) for e in examples]
    same = sum(
        r.expression is not None and truth_table(r.expression, voc) == truth_table(parse_valid(e.target, voc), voc)
        for r, e in zip(readings, examples)
    )
    assert same >= 0.95 * len(examples), same


def test_a_refusal_inside_a_question_offers_an_example_from_the_options_at_hand():
    from robotask.cli.models import load_translator
    from robotask.core.language.vocabulary import example_for

    error = load_translator("two").translate("the bigger one").error
    assert '"the red one"' in error
    assert example_for(error, "blue", by_type=False).endswith('e.g. "the blue one"')
    assert example_for(error, "key", by_type=True).endswith('e.g. "the key"')


SAVE_ONE = """
import sys, torch
from robotask.core.attributes import vocabulary
from robotask.core.language.model import Translator, TranslatorConfig
from robotask.core.language.training import build_t5
torch.manual_seed(0)
config = TranslatorConfig(d_model=16, d_ff=16, num_heads=2, num_layers=1, num_decoder_layers=1)
Translator(build_t5(config, vocabulary("two")), vocabulary("two"), {"config": {}}).save(sys.argv[1])
"""


def test_the_same_weights_are_the_same_bytes_in_every_process(tmp_path):
    """The tied weights' names in the file header come in an order of their own in each process (hash
    randomisation): a saved translator sorts them, so a training run's checksum is reproducible."""
    import hashlib
    import os
    import subprocess
    import sys

    digests = set()
    for seed in ("1", "2", "3"):
        out = tmp_path / seed
        subprocess.run(
            [sys.executable, "-c", SAVE_ONE, str(out)],
            check=True,
            capture_output=True,
            env={**os.environ, "PYTHONHASHSEED": seed},
        )
        digests.add(hashlib.sha256((out / "model.safetensors").read_bytes()).hexdigest())
    assert len(digests) == 1
