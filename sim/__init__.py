"""Simulator: terrain, vehicle and turnover referee, laser-image renderer, device emulators and the
virtual-time runner. Pure numpy except the emulators (ptys) and plotting."""
