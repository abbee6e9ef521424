"""rayonet's algorithms written in PyTorch, on the parameters of tests/reference/rayonet_reference.py.

bench/pytorch_compare.py times these next to rayonet, so that PyTorch computes what rayonet
computes the way rayonet computes it (each function names the rayonet code it follows):
  projected_local      forward: conv_local (1x1) applied to each source map at its own
                       resolution, then upsampled and summed, instead of the 512-channel
                       concatenation at S/2 (core/model/encoder.cpp, encoder_forward)
  local_at_rays        training: each source map sampled at the rays as if upsampled to S/2,
                       conv_local on the B*T sampled rows only; the 512-channel map is never
                       built (core/model/encoder.hpp, encoder_local_at_rays)
  FoldedDecoder        forward: the mixer and decoder as Linear layers on [rays, channels]
                       rows, each eval-mode CBN folded to a per-column affine map of the image
                       (core/model/decoder_inference.hpp)
  RowDecoder           training: the same Linear layout, CBN with batch statistics over the
                       B*T rays (updating the running statistics, as the reference)
All of them are exact rewrites (linear maps commuted or merged): their outputs equal the
reference's up to float rounding, which pytorch_compare.py checks before timing.
"""
import torch
import torch.nn as nn
import torch.nn.functional as F

from rayonet_reference import IMAGENET_MEAN, IMAGENET_STD


def encoder_sources(enc, image):
    """The ResNet trunk as rayonet runs it: z [B, global_dim] and the four local sources
    (f0 at S/2, layer1..3 at S/4, S/8, S/16)."""
    mean = torch.tensor(IMAGENET_MEAN, dtype=image.dtype, device=image.device).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD, dtype=image.dtype, device=image.device).view(1, 3, 1, 1)
    x = (image - mean) / std
    f = enc.features
    f0 = F.relu(f.bn1(f.conv1(x)))
    f1 = f.layer1(F.max_pool2d(f0, 3, 2, 1))
    f2 = f.layer2(f1)
    f3 = f.layer3(f2)
    f4 = f.layer4(f3)
    z = enc.fc_global(enc.fc(f4.mean(dim=(2, 3))))
    return z, [f0, f1, f2, f3]


def conv_local_slices(enc, sources):
    """conv_local's weight as [local_dim, 512], split by the sources' channel ranges."""
    w = enc.conv_local.weight.flatten(1)
    widths = [t.shape[1] for t in sources]
    return torch.split(w, widths, dim=1)


def projected_local(enc, sources):
    """C [B, local_dim, S/2, S/2] = conv_local(concat(f0, up(f1), up(f2), up(f3))), computed as
    conv_local's slice applied to each source, then upsampled (both are linear and commute)."""
    size = sources[0].shape[-2:]
    local = None
    for src, w in zip(sources, conv_local_slices(enc, sources)):
        part = F.conv2d(src, w[:, :, None, None])
        if part.shape[-2:] != size:
            part = F.interpolate(part, size=size, mode="bilinear", align_corners=True)
        local = part if local is None else local + part
    return local + enc.conv_local.bias.view(1, -1, 1, 1)


def ray_pixels(p, height, width):
    """The four S/2 pixels around each ray and their bilinear weights (align_corners=True,
    border): grid [B, T, 4, 2] of the pixel centres in grid_sample's [-1, 1], weights [B, T, 4]."""
    x = p[..., 0] * (width - 1)
    y = p[..., 1] * (height - 1)
    x0 = x.floor().clamp(0, width - 1)
    y0 = y.floor().clamp(0, height - 1)
    x1 = (x0 + 1).clamp(max=width - 1)
    y1 = (y0 + 1).clamp(max=height - 1)
    wx, wy = x - x0, y - y0
    xs = torch.stack([x0, x1, x0, x1], dim=-1)
    ys = torch.stack([y0, y0, y1, y1], dim=-1)
    weights = torch.stack([(1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy], dim=-1)
    grid = torch.stack([2 * xs / (width - 1) - 1, 2 * ys / (height - 1) - 1], dim=-1)
    return grid, weights


def local_at_rays(enc, sources, p):
    """C_p [B, T, local_dim] (L2-normalised) without the full map: f0 sampled at the rays,
    each coarser source at the four S/2 pixels around each ray (the values up() gives them)
    and blended with the ray's bilinear weights, then conv_local on the B*T rows."""
    B, T = p.shape[:2]
    h, w = sources[0].shape[-2:]
    grid, weights = ray_pixels(p, h, w)
    cols = [F.grid_sample(sources[0], (2 * p - 1).unsqueeze(2), mode="bilinear", padding_mode="border",
                          align_corners=True).squeeze(3)]  # [B, C0, T]
    for src in sources[1:]:
        at = F.grid_sample(src, grid, mode="bilinear", padding_mode="border", align_corners=True)  # [B, C, T, 4]
        cols.append((at * weights.unsqueeze(1)).sum(dim=3))
    rows = torch.cat(cols, dim=1).transpose(1, 2).reshape(B * T, -1)
    c_p = F.linear(rows, enc.conv_local.weight.flatten(1), enc.conv_local.bias)
    return F.normalize(c_p, dim=1).view(B, T, -1)


def mixer_rows(dec, p, c_p):
    """The mixer (ResnetBlockFC, already Linear layers) on rows [R, 2 + local_dim] -> [R, hidden]."""
    net = torch.cat([p, c_p], dim=-1)
    for i in range(dec.cfg.mixer_blocks):
        blk = getattr(dec, f"fc_geo{i + 1}")
        h = blk.fc_0(F.relu(net))
        dx = blk.fc_1(F.relu(h))
        net = (net if blk.shortcut is None else blk.shortcut(net)) + dx
    return net


def as_matrix(conv):
    return conv.weight.flatten(1)


def condition(z, s):
    return torch.cat([z, s.unsqueeze(1)], dim=1)  # [B, global_dim + 1]


class FoldedDecoder(nn.Module):
    """Eval mode, one image: relu(CBN(x)) = relu(a * x + b) with a = gamma / sqrt(var + eps),
    b = beta - mean * a (gamma, beta from the image's condition); fc_0's bn_1 folds into fc_0's
    output (x W^T) * a + (a * bias + b), so the weights stay constant (prepackable) and the
    per-image part is a column scale and shift, as DecoderInference's GEMM epilogues."""

    def __init__(self, decoder):
        super().__init__()
        self.dec = decoder

    def affine(self, cbn, c):
        gamma = F.linear(c, as_matrix(cbn.conv_gamma), cbn.conv_gamma.bias)[0]
        beta = F.linear(c, as_matrix(cbn.conv_beta), cbn.conv_beta.bias)[0]
        a = gamma * torch.rsqrt(cbn.bn.running_var + cbn.bn.eps)
        return a, beta - cbn.bn.running_mean * a

    def fold(self, z, s):
        """The image's per-column maps, once per image: a list of tensors for forward()."""
        c = condition(z, s)
        folded = []
        for i in range(self.dec.cfg.decoder_blocks):
            blk = getattr(self.dec, f"block{i}")
            a0, b0 = self.affine(blk.bn_0, c)
            a1, b1 = self.affine(blk.bn_1, c)
            folded += [a0, b0, a1, a1 * blk.fc_0.bias + b1]
        folded += list(self.affine(self.dec.bn, c))
        return folded

    def forward(self, p, c_p, folded):
        """p [R, 2], c_p [R, local_dim] -> probabilities [R, samples]."""
        x = mixer_rows(self.dec, p, c_p)
        for i in range(self.dec.cfg.decoder_blocks):
            blk = getattr(self.dec, f"block{i}")
            a0, b0, a1, c1 = folded[4 * i:4 * i + 4]
            t = F.relu(F.linear(F.relu(x * a0 + b0), as_matrix(blk.fc_0)) * a1 + c1)
            x = x + F.linear(t, as_matrix(blk.fc_1), blk.fc_1.bias)
        a, b = folded[-2:]
        return torch.sigmoid(F.linear(F.relu(x * a + b), as_matrix(self.dec.fc_out), self.dec.fc_out.bias))


class RowDecoder(nn.Module):
    """Train mode on rows [B * T, channels]: each CBN normalises with the batch statistics of
    all B*T rays (and updates the running ones), then scales and shifts by its image's gamma
    and beta, as decoder_forward in BatchNormMode::Train."""

    def __init__(self, decoder):
        super().__init__()
        self.dec = decoder

    def cbn(self, cbn, x, c, T):
        gamma = F.linear(c, as_matrix(cbn.conv_gamma), cbn.conv_gamma.bias)
        beta = F.linear(c, as_matrix(cbn.conv_beta), cbn.conv_beta.bias)
        bn = cbn.bn
        xn = F.batch_norm(x, bn.running_mean, bn.running_var, training=True, momentum=bn.momentum, eps=bn.eps)
        B = c.shape[0]
        return (xn.view(B, T, -1) * gamma.unsqueeze(1) + beta.unsqueeze(1)).view(B * T, -1)

    def forward(self, p, c_p, z, s):
        """p [B, T, 2], c_p [B, T, local_dim] -> logits [B, T, samples]."""
        B, T = p.shape[:2]
        c = condition(z, s)
        x = mixer_rows(self.dec, p.reshape(B * T, 2), c_p.reshape(B * T, -1))
        for i in range(self.dec.cfg.decoder_blocks):
            blk = getattr(self.dec, f"block{i}")
            h = F.linear(F.relu(self.cbn(blk.bn_0, x, c, T)), as_matrix(blk.fc_0), blk.fc_0.bias)
            x = x + F.linear(F.relu(self.cbn(blk.bn_1, h, c, T)), as_matrix(blk.fc_1), blk.fc_1.bias)
        out = F.linear(F.relu(self.cbn(self.dec.bn, x, c, T)), as_matrix(self.dec.fc_out), self.dec.fc_out.bias)
        return out.view(B, T, -1)


class SameForward(nn.Module):
    """The eval forward of one image as reconstruct() runs it: encode() once (z, C with
    projected_local, the image's folded CBNs), then decode() per ray chunk."""

    def __init__(self, model):
        super().__init__()
        self.model = model
        self.folded_decoder = FoldedDecoder(model.decoder)

    def encode(self, image, s):
        z, sources = encoder_sources(self.model.encoder, image)
        return projected_local(self.model.encoder, sources), self.folded_decoder.fold(z, s)

    def decode(self, local, p, folded):
        """p [R, 2] -> probabilities [R, samples]."""
        grid = (2 * p - 1).view(1, -1, 1, 2)
        c_p = F.grid_sample(local, grid, mode="bilinear", padding_mode="border", align_corners=True)
        c_p = F.normalize(c_p.view(local.shape[1], -1).t(), dim=1)
        return self.folded_decoder(p, c_p, folded)


class SameTrain(nn.Module):
    """The train-mode forward as rayonet trains: local_at_rays, then RowDecoder; logits [B, T, M]."""

    def __init__(self, model):
        super().__init__()
        self.model = model
        self.row_decoder = RowDecoder(model.decoder)

    def forward(self, image, p, s):
        z, sources = encoder_sources(self.model.encoder, image)
        return self.row_decoder(p, local_at_rays(self.model.encoder, sources, p), z, s)
