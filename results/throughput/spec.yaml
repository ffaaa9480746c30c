{
 "variants": {
  "tops-npg-q": {
   "algo": "tops-npg",
   "settings": {
    "critic": "q"
   }
  }
 },
 "envs": [
  "HalfCheetah-v5",
  "Hopper-v5"
 ],
 "seeds": [
  2,
  3,
  4,
  5,
  6
 ],
 "steps": 100000,
 "eval_interval": 10000,
 "eval_episodes": 10,
 "final_eval_episodes": 100,
 "checkpoint_every": 5,
 "settings": {
  "lam": 1.0,
  "gamma": 0.99,
  "action_noise": 0.1
 },
 "algo_settings": {},
 "actor_env_settings": {
  "npg": {
   "HalfCheetah-v5": {
    "npg_max_kl": 0.01,
    "critic_lr": 0.0005
   },
   "Hopper-v5": {
    "npg_max_kl": 0.01,
    "critic_lr": 0.01
   }
  }
 },
 "name": "throughput-sample-tops-npg-q",
 "algos": [
  "tops-npg-q"
 ],
 "pair_settings": {
  "tops-npg-q": {
   "HalfCheetah-v5": {
    "npg_max_kl": 0.03
   },
   "Hopper-v5": {
    "npg_max_kl": 0.03
   }
  }
 }
}