"""Ray-ONet in plain PyTorch: the independent reference that rayonet's network is checked against.

Written from ../shared/docs/SPEC.md section 1, with the reference implementation's module
names, so `state_dict()` keys are the checkpoint names rayonet uses
(encoder.features.layer1.0.conv1.weight, decoder.fc_geo1.fc_0.weight,
decoder.block0.bn_0.conv_gamma.weight, ...). Needs only torch (no torchvision).
"""
from dataclasses import dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F


@dataclass
class Config:
    image_size: int = 224
    widths: list = field(default_factory=lambda: [64, 128, 256, 512])
    global_dim: int = 256
    local_dim: int = 256
    hidden_dim: int = 256
    mixer_blocks: int = 3
    decoder_blocks: int = 5
    samples: int = 128
    depth_min: float = 0.63
    depth_max: float = 2.16
    default_scale: float = 1.5

    @staticmethod
    def tiny():
        # Must equal rayonet's ModelConfig::tiny().
        return Config(image_size=64, widths=[8, 8, 16, 16], global_dim=16, local_dim=16, hidden_dim=16,
                      mixer_blocks=2, decoder_blocks=2, samples=8)


# ---- encoder: torchvision's ResNet-18 layout, written out ----
class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x):
        out = F.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        identity = x if self.downsample is None else self.downsample(x)
        return F.relu(out + identity)


class ResNet18Trunk(nn.Module):
    def __init__(self, widths):
        super().__init__()
        self.conv1 = nn.Conv2d(3, widths[0], 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(widths[0])
        cin = widths[0]
        for i, w in enumerate(widths):
            stride = 1 if i == 0 else 2
            setattr(self, f"layer{i + 1}", nn.Sequential(BasicBlock(cin, w, stride), BasicBlock(w, w, 1)))
            cin = w


IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class Encoder(nn.Module):
    def __init__(self, cfg: Config):
        super().__init__()
        self.cfg = cfg
        self.features = ResNet18Trunk(cfg.widths)
        self.fc = nn.Linear(cfg.widths[3], cfg.global_dim)
        self.fc_global = nn.Linear(cfg.global_dim, cfg.global_dim)
        w = cfg.widths
        self.conv_local = nn.Conv2d(w[0] + w[0] + w[1] + w[2], cfg.local_dim, 1)

    def forward(self, image):
        """image [B, 3, S, S] in [0, 1] -> z [B, global_dim], C [B, local_dim, S/2, S/2]."""
        mean = torch.tensor(IMAGENET_MEAN, dtype=image.dtype, device=image.device).view(1, 3, 1, 1)
        std = torch.tensor(IMAGENET_STD, dtype=image.dtype, device=image.device).view(1, 3, 1, 1)
        x = (image - mean) / std
        f = self.features
        f0 = F.relu(f.bn1(f.conv1(x)))
        f1 = f.layer1(F.max_pool2d(f0, 3, 2, 1))
        f2 = f.layer2(f1)
        f3 = f.layer3(f2)
        f4 = f.layer4(f3)
        z = self.fc_global(self.fc(f4.mean(dim=(2, 3))))
        size = f0.shape[-2:]
        up = [F.interpolate(t, size=size, mode="bilinear", align_corners=True) for t in (f1, f2, f3)]
        local = self.conv_local(torch.cat([f0] + up, dim=1))
        return z, local


# ---- mixer and decoder ----
class ResnetBlockFC(nn.Module):
    def __init__(self, size_in, size_out):
        super().__init__()
        size_h = min(size_in, size_out)
        self.fc_0 = nn.Linear(size_in, size_h)
        self.fc_1 = nn.Linear(size_h, size_out)
        self.shortcut = nn.Linear(size_in, size_out, bias=False) if size_in != size_out else None
        nn.init.zeros_(self.fc_1.weight)

    def forward(self, x):
        net = self.fc_0(F.relu(x))
        dx = self.fc_1(F.relu(net))
        x_s = x if self.shortcut is None else self.shortcut(x)
        return x_s + dx


class CBatchNorm1d(nn.Module):
    def __init__(self, c_dim, f_dim):
        super().__init__()
        self.conv_gamma = nn.Conv1d(c_dim, f_dim, 1)
        self.conv_beta = nn.Conv1d(c_dim, f_dim, 1)
        self.bn = nn.BatchNorm1d(f_dim, affine=False)
        nn.init.zeros_(self.conv_gamma.weight)
        nn.init.zeros_(self.conv_beta.weight)
        nn.init.ones_(self.conv_gamma.bias)
        nn.init.zeros_(self.conv_beta.bias)

    def forward(self, x, c):
        """x [B, f_dim, T], c [B, c_dim]."""
        c = c.unsqueeze(2)
        return self.conv_gamma(c) * self.bn(x) + self.conv_beta(c)


class CResnetBlockConv1d(nn.Module):
    def __init__(self, c_dim, size):
        super().__init__()
        self.bn_0 = CBatchNorm1d(c_dim, size)
        self.bn_1 = CBatchNorm1d(c_dim, size)
        self.fc_0 = nn.Conv1d(size, size, 1)
        self.fc_1 = nn.Conv1d(size, size, 1)
        nn.init.zeros_(self.fc_1.weight)

    def forward(self, x, c):
        net = self.fc_0(F.relu(self.bn_0(x, c)))
        dx = self.fc_1(F.relu(self.bn_1(net, c)))
        return x + dx


class Decoder(nn.Module):
    def __init__(self, cfg: Config):
        super().__init__()
        size_in = 2 + cfg.local_dim
        for i in range(cfg.mixer_blocks):
            setattr(self, f"fc_geo{i + 1}", ResnetBlockFC(size_in, cfg.hidden_dim))
            size_in = cfg.hidden_dim
        c_dim = cfg.global_dim + 1
        for i in range(cfg.decoder_blocks):
            setattr(self, f"block{i}", CResnetBlockConv1d(c_dim, cfg.hidden_dim))
        self.bn = CBatchNorm1d(c_dim, cfg.hidden_dim)
        self.fc_out = nn.Conv1d(cfg.hidden_dim, cfg.samples, 1)
        self.cfg = cfg

    def forward(self, p, local_feature, z, s):
        """p [B, T, 2], local_feature C_p [B, T, local_dim], z [B, global_dim], s [B] -> logits [B, T, M]."""
        net = torch.cat([p, local_feature], dim=2)
        for i in range(self.cfg.mixer_blocks):
            net = getattr(self, f"fc_geo{i + 1}")(net)
        c = torch.cat([z, s.unsqueeze(1)], dim=1)
        net = net.transpose(1, 2)
        for i in range(self.cfg.decoder_blocks):
            net = getattr(self, f"block{i}")(net, c)
        out = self.fc_out(F.relu(self.bn(net, c)))
        return out.transpose(1, 2)


def sample_local(local, p):
    """C_p: grid_sample at (2u-1, 2v-1), bilinear, border, align_corners=True, then L2-normalised."""
    grid = (2.0 * p - 1.0).unsqueeze(2)  # [B, T, 1, 2], (x = u along width, y = v)
    sampled = F.grid_sample(local, grid, mode="bilinear", padding_mode="border", align_corners=True)
    return F.normalize(sampled.squeeze(3).transpose(1, 2), dim=2)


class RayONet(nn.Module):
    def __init__(self, cfg: Config):
        super().__init__()
        self.cfg = cfg
        self.encoder = Encoder(cfg)
        self.decoder = Decoder(cfg)

    def forward(self, image, p, s):
        z, local = self.encoder(image)
        return self.decoder(p, sample_local(local, p), z, s)


def ray_loss(logits, occupancy):
    """BCE with logits, summed over the M samples, averaged over rays and images."""
    bce = F.binary_cross_entropy_with_logits(logits, occupancy, reduction="none")
    return bce.sum(dim=-1).mean()
