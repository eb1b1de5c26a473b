"""``python -m badminton_rl.export <checkpoint> --out policies/target_known``."""

from badminton_rl.rl.export import main

if __name__ == "__main__":
    main()
