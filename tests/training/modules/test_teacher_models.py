"""The teachers' networks: shapes, what each encoder reads, export, and conversion to the torch-only policy."""

import pytest
import torch
from tensordict import TensorDict

from paloco_drake.policy.teacher import (
    FORCE_SIZE,
    STATE_SIZE,
    TERRAIN_SIZE,
    EncoderSizes,
    TeacherPolicy,
    make_encoder,
)
from training.modules.teacher import TeacherActorModel, with_state_input

BATCH = 6
OBS_GROUPS = {"actor": ["policy", "force", "terrain", "state"]}


def observations(seed: int = 0) -> TensorDict:
    generator = torch.Generator().manual_seed(seed)
    sizes = {"policy": 45, "force": FORCE_SIZE, "terrain": TERRAIN_SIZE, "state": STATE_SIZE}
    return TensorDict(
        {name: torch.randn(BATCH, size, generator=generator) for name, size in sizes.items()}, batch_size=[BATCH]
    )


def actor(variant: str, **kwargs) -> TeacherActorModel:
    torch.manual_seed(0)
    return TeacherActorModel(
        observations(),
        OBS_GROUPS,
        "actor",
        12,
        variant=variant,
        distribution_cfg={"class_name": "GaussianDistribution", "init_std": 1.0},
        **kwargs,
    )


@pytest.mark.parametrize("variant, latent_dim", [("paloco", 22), ("sefa", 22), ("robust", 19)])
def test_shapes_follow_the_paper(variant, latent_dim):
    model = actor(variant)
    assert model.encoder.latent_dim == latent_dim
    assert model.privileged_latent(observations()).shape == (BATCH, latent_dim)
    assert model(observations()).shape == (BATCH, 12)
    linear_widths = [layer.out_features for layer in model.mlp if isinstance(layer, torch.nn.Linear)]
    assert linear_widths == [512, 256, 128, 12]
    assert model.mlp[0].in_features == 45 + latent_dim


def test_each_paloco_encoder_reads_only_its_own_group():
    encoder = make_encoder("paloco")
    force, terrain, state = torch.randn(4, FORCE_SIZE), torch.randn(4, TERRAIN_SIZE), torch.randn(4, STATE_SIZE)
    base = encoder(force, terrain, state)
    slices = encoder.latent_slices
    for name, changed in (
        ("force", (force + 1.0, terrain, state)),
        ("terrain", (force, terrain + 1.0, state)),
        ("state", (force, terrain, state + 1.0)),
    ):
        latent = encoder(*changed)
        for other, part in slices.items():
            moved = not torch.allclose(latent[:, part], base[:, part])
            assert moved == (other == name), f"changing {name} moved l^{other}: {moved}"


def test_the_robust_encoder_never_reads_force():
    encoder = make_encoder("robust")
    terrain, state = torch.randn(4, TERRAIN_SIZE), torch.randn(4, STATE_SIZE)
    torch.testing.assert_close(
        encoder(torch.randn(4, FORCE_SIZE), terrain, state), encoder(torch.randn(4, FORCE_SIZE), terrain, state)
    )
    assert not any(name.startswith("force") for name, _ in encoder.named_parameters())


def test_the_sefa_encoder_mixes_all_groups():
    encoder = make_encoder("sefa")
    force, terrain, state = torch.randn(4, FORCE_SIZE), torch.randn(4, TERRAIN_SIZE), torch.randn(4, STATE_SIZE)
    base = encoder(force, terrain, state)
    for changed in ((force + 1, terrain, state), (force, terrain + 1, state), (force, terrain, state + 1)):
        assert not torch.allclose(encoder(*changed), base)


@pytest.mark.parametrize("variant", ["paloco", "sefa", "robust"])
def test_teacher_policy_and_torchscript_export_give_the_same_actions(variant):
    model = actor(variant)
    obs = observations(1)
    mean_action = model(obs)  # deterministic output: the Gaussian's mean
    policy = model.to_teacher_policy()
    arguments = (obs["policy"], obs["force"], obs["terrain"], obs["state"])
    torch.testing.assert_close(policy(*arguments), mean_action, rtol=0, atol=1e-6)
    scripted = torch.jit.script(model.as_jit())
    torch.testing.assert_close(scripted(*arguments), mean_action, rtol=0, atol=1e-6)


def test_lean_encoder_sizes_and_bad_keys():
    model = actor("paloco", hidden_dims=(128, 64), encoder_sizes={"terrain_hidden": [64, 32]})
    assert model.encoder.terrain_encoder[0].out_features == 64
    assert model.encoder_sizes == EncoderSizes(terrain_hidden=(64, 32))
    with pytest.raises(ValueError, match="unknown encoder size keys"):
        actor("paloco", encoder_sizes={"terrain_layers": [64]})
    with pytest.raises(ValueError, match="unknown teacher variant"):
        actor("mefa")
    with pytest.raises(ValueError, match="observation groups"):
        TeacherActorModel(observations(), {"actor": ["policy"]}, "actor", 12)


@pytest.mark.parametrize("variant", ["paloco", "sefa", "robust"])
def test_a_teacher_of_s_t_widened_to_a_t_acts_as_before_until_a_t_weights_move(variant):
    """with_state_input: zero weights on A_t's columns, so the fine-tune starts from the old teacher's actions."""
    torch.manual_seed(1)
    old = TeacherPolicy(variant, 45, 12, (64, 32), {"terrain_hidden": [32], "single_hidden": [32]}).eval()
    wide = TeacherPolicy(
        variant, 45, 12, (64, 32), {"terrain_hidden": [32], "single_hidden": [32], "state_input": STATE_SIZE + 12}
    ).eval()
    wide.encoder.load_state_dict(with_state_input(old.encoder.state_dict(), variant, STATE_SIZE + 12))
    wide.actor.load_state_dict(old.actor.state_dict())
    observation, force = torch.randn(4, 45), torch.randn(4, FORCE_SIZE)
    terrain, state, actuators = torch.randn(4, TERRAIN_SIZE), torch.randn(4, STATE_SIZE), torch.randn(4, 12)
    with torch.no_grad():
        before = old(observation, force, terrain, state)
        after = wide(observation, force, terrain, torch.cat([state, actuators], dim=-1))
        torch.testing.assert_close(after, before, rtol=0, atol=1e-6)
        # The check can fail: one weight on an A_t column moves the actions.
        first = wide.encoder.encoder[0] if variant == "sefa" else wide.encoder.state_encoder[0]
        column = TERRAIN_SIZE + STATE_SIZE if variant == "sefa" else STATE_SIZE
        first.weight[:, column] += 1.0
        assert (wide(observation, force, terrain, torch.cat([state, actuators], dim=-1)) - before).abs().max() > 1e-3
    assert with_state_input(old.encoder.state_dict(), variant, STATE_SIZE).keys() == old.encoder.state_dict().keys()
    with pytest.raises(ValueError, match="cannot be made to read 30"):
        with_state_input(old.encoder.state_dict(), variant, 30)


def test_the_state_encoder_takes_the_envs_state_group_and_refuses_another():
    wide = observations()
    wide["state"] = torch.randn(BATCH, STATE_SIZE + 12)
    torch.manual_seed(0)
    model = TeacherActorModel(
        wide, OBS_GROUPS, "actor", 12, distribution_cfg={"class_name": "GaussianDistribution", "init_std": 1.0}
    )
    assert model.encoder.state_encoder[0].in_features == STATE_SIZE + 12
    assert model.teacher_policy_kwargs()["encoder_sizes"]["state_input"] == STATE_SIZE + 12
    assert model.to_teacher_policy().state_size == STATE_SIZE + 12
    with pytest.raises(ValueError, match="takes 40 values but the env's state group has 28"):
        TeacherActorModel(observations(), OBS_GROUPS, "actor", 12, encoder_sizes={"state_input": 40})
    with pytest.raises(ValueError, match="state_input must be one of"):
        EncoderSizes(state_input=30)


@pytest.mark.parametrize(
    "variant, groups",
    [("paloco", ["terrain", "state", "force"]), ("sefa", ["single"]), ("robust", ["terrain", "state"])],
)
def test_each_encoders_latent_is_its_slice_of_l_by_the_encoders_name(variant, groups):
    encoder = make_encoder(variant)
    force, terrain, state = torch.randn(4, FORCE_SIZE), torch.randn(4, TERRAIN_SIZE), torch.randn(4, STATE_SIZE)
    latent = encoder(force, terrain, state)
    parts = encoder.encoder_latents(force, terrain, state)
    assert list(parts) == list(encoder.latent_slices) == groups
    for group, part in parts.items():
        torch.testing.assert_close(part, latent[:, encoder.latent_slices[group]], rtol=0, atol=0)
    assert sum(part.shape[-1] for part in parts.values()) == encoder.latent_dim
